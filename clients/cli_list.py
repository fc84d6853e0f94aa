"""``graphwrit3r list [--server URL] [--limit N] [--json]``: the scene graphs stored on a server, newest first."""

from __future__ import annotations

import argparse
import json

from graphwrit3r.schemas.api import SceneGraphSummary

from .cli_common import EXIT_OK, add_server_argument, report_error, server_url
from .config import default_api_key
from .errors import INVALID_INPUT, GraphWriterError
from .sync_client import GraphWriterClient

PAGE_SIZE = 100


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_server_argument(parser)
    parser.add_argument("--limit", type=int, default=None, metavar="N", help="at most N graphs (default: all)")
    parser.add_argument("--json", action="store_true", help="one JSON object per line (JSON Lines), for scripts")


def format_row(summary: SceneGraphSummary) -> str:
    created = summary.created_at.strftime("%Y-%m-%d %H:%M:%S")
    return (f"{summary.id}  {created}  {summary.object_count:>4} objects  {summary.relationship_count:>4} relationships  "
            f"{summary.source}")


def run(args: argparse.Namespace) -> int:
    if args.limit is not None and args.limit < 1:
        return report_error("list", GraphWriterError(INVALID_INPUT, "--limit must be >= 1"))
    shown = 0
    try:
        with GraphWriterClient(server_url(args), api_key=default_api_key()) as client:
            for summary in client.iter_graphs(page_size=min(PAGE_SIZE, args.limit or PAGE_SIZE)):
                if args.limit is not None and shown >= args.limit:
                    break
                print(json.dumps(summary.model_dump(mode="json")) if args.json else format_row(summary))
                shown += 1
    except GraphWriterError as error:
        return report_error("list", error)
    return EXIT_OK
