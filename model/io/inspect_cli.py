"""``graphwrit3r inspect FILE``: read a scan and print one JSON object describing it.

Exit status 0 with ``{"format", "modality", "count", "kept", "dropped", "bounds"}`` on stdout;
3 (bad input) with the ``{"error": {"code", "message"}}`` line on stderr when the file cannot be
read (the convention of every command, docs/cli.md).
"""

from __future__ import annotations

import argparse
import json

from graphwrit3r.cli_output import EXIT_BAD_INPUT, EXIT_OK, EXIT_USAGE, report
from graphwrit3r.model.io.limits import ReadLimits
from graphwrit3r.model.io.read import read_scan
from graphwrit3r.model.io.types import ScanFormatError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="scan file: PLY (point cloud, 3DGS, SuperSplat), .splat or .spz")
    parser.add_argument("--max-points", type=int, default=None, help="downsample beyond this many points")
    parser.add_argument("--notes", action="store_true", help="also print the reader's notes")


def describe(path: str, limits: ReadLimits | None = None, notes: bool = False) -> dict:
    """The JSON-able summary ``inspect`` prints (raises ScanFormatError)."""
    scan = read_scan(path, limits=limits)
    report = scan.report
    summary = {
        "format": report.format,
        "modality": scan.modality.value,
        "count": report.count,
        "kept": report.kept,
        "dropped": dict(report.dropped),
        "bounds": [[float(v) for v in scan.xyz.min(axis=0)], [float(v) for v in scan.xyz.max(axis=0)]],
    }
    if notes:
        summary["notes"] = list(report.notes)
    return summary


def run(args: argparse.Namespace) -> int:
    try:
        limits = ReadLimits(max_points=args.max_points) if args.max_points is not None else None
    except ValueError as exc:
        return report("inspect", "invalid_argument", str(exc), EXIT_USAGE)
    try:
        summary = describe(args.file, limits, args.notes)
    except ScanFormatError as exc:
        return report("inspect", exc.code, exc.message, EXIT_BAD_INPUT, exc.details)
    print(json.dumps(summary))
    return EXIT_OK
