"""``graphwrit3r export GRAPH_ID --format F --server URL [-o FILE]``: fetch a stored graph as a file."""

from __future__ import annotations

import argparse
import io
import sys
import zipfile
from pathlib import Path

from graphwrit3r.cli_output import report

from .calls import EXPORT_FORMATS, EXPORT_SUFFIXES
from .cli_common import EXIT_OK, EXIT_USAGE, add_server_argument, report_error, server_url, write_output
from .config import default_api_key
from .errors import GraphWriterError
from .sync_client import GraphWriterClient

BINARY_FORMATS = ("glb", "3dssg")
UNPACKED_FORMATS = ("3dssg",)  # zips whose members the benchmark's tools read as separate files


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("graph_id", metavar="GRAPH_ID", help="id of a scene graph stored on the server")
    parser.add_argument("--format", "-f", choices=EXPORT_FORMATS, default="json", help="export format (default json)")
    add_server_argument(parser)
    parser.add_argument(
        "-o", "--output", default=None, metavar="FILE",
        help="where to write (default stdout; '.' writes GRAPH_ID<suffix> in the current folder; for 3dssg a "
             "folder (an existing one, or a path ending in '/') receives objects.json and relationships.json)",
    )


def run(args: argparse.Namespace) -> int:
    out = args.output
    if out == ".":
        out = f"{args.graph_id}{EXPORT_SUFFIXES[args.format]}"
    if out in (None, "-") and args.format in BINARY_FORMATS and sys.stdout.isatty():
        return report("export", "binary_to_terminal", f"{args.format} is binary; give -o FILE or redirect stdout", EXIT_USAGE)
    try:
        with GraphWriterClient(server_url(args), api_key=default_api_key()) as client:
            data = client.export(args.graph_id, args.format)
    except GraphWriterError as error:
        return report_error("export", error)
    if args.format in UNPACKED_FORMATS and out is not None and _is_folder(out):
        names = _unpack(data, Path(out))
        print(f"wrote {', '.join(names)} of {args.format} to {out}", file=sys.stderr)
        return EXIT_OK
    write_output(data, out)
    if out not in (None, "-"):
        print(f"wrote {len(data)} bytes of {args.format} to {out}", file=sys.stderr)
    return EXIT_OK


def _is_folder(out: str) -> bool:
    return out.endswith(("/", "\\")) or Path(out).is_dir()


def _unpack(archive: bytes, folder: Path) -> list[str]:
    """Write each member of the server's zip as its own file in ``folder``; the names are the server's."""
    with zipfile.ZipFile(io.BytesIO(archive)) as members:
        names = [Path(name).name for name in members.namelist()]  # never a path out of ``folder``
        for member, name in zip(members.namelist(), names, strict=True):
            write_output(members.read(member), folder / name)
    return names
