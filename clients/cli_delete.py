"""``graphwrit3r delete GRAPH_ID... [--server URL] [--missing-ok]``: remove stored scene graphs."""

from __future__ import annotations

import argparse
import sys

from .cli_common import EXIT_OK, add_server_argument, report_error, server_url
from .config import default_api_key
from .errors import GraphWriterError, NotFoundError
from .sync_client import GraphWriterClient


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("graph_ids", metavar="GRAPH_ID", nargs="+", help="ids of stored scene graphs")
    add_server_argument(parser)
    parser.add_argument("--missing-ok", action="store_true", help="an id the server does not hold is not an error")


def run(args: argparse.Namespace) -> int:
    """Delete each id in turn; stop at the first failure (the ones before it stay deleted, as printed)."""
    try:
        with GraphWriterClient(server_url(args), api_key=default_api_key()) as client:
            for graph_id in args.graph_ids:
                try:
                    client.delete_graph(graph_id)
                except NotFoundError:
                    if not args.missing_ok:
                        raise
                    print(f"{graph_id}: not stored", file=sys.stderr)
                    continue
                print(f"deleted {graph_id}")
    except GraphWriterError as error:
        return report_error("delete", error)
    return EXIT_OK
