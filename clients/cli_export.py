"""``graphwrit3r export GRAPH_ID --format F --server URL [-o FILE]``: fetch a stored graph as a file."""

from __future__ import annotations

import argparse
import sys

from graphwrit3r.cli_output import report

from .calls import EXPORT_FORMATS, EXPORT_SUFFIXES
from .cli_common import EXIT_OK, EXIT_USAGE, add_server_argument, report_error, server_url, write_output
from .config import default_api_key
from .errors import GraphWriterError
from .sync_client import GraphWriterClient

BINARY_FORMATS = ("glb",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("graph_id", metavar="GRAPH_ID", help="id of a scene graph stored on the server")
    parser.add_argument("--format", "-f", choices=EXPORT_FORMATS, default="json", help="export format (default json)")
    add_server_argument(parser)
    parser.add_argument(
        "-o", "--output", default=None, metavar="FILE",
        help="where to write (default stdout; '.' writes GRAPH_ID<suffix> in the current folder)",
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
    write_output(data, out)
    if out not in (None, "-"):
        print(f"wrote {len(data)} bytes of {args.format} to {out}", file=sys.stderr)
    return EXIT_OK
