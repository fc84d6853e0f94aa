"""``graphwrit3r query GRAPH_ID "text" --server URL``: ask a stored graph a question in plain words."""

from __future__ import annotations

import argparse
import sys

from graphwrit3r.schemas.query import TOP_K_MAX, QueryRequest, QueryResult

from .cli_common import EXIT_OK, add_server_argument, report_error, server_url
from .config import default_api_key
from .errors import INVALID_INPUT, GraphWriterError
from .sync_client import GraphWriterClient


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("graph_id", metavar="GRAPH_ID", help="id of a scene graph stored on the server")
    parser.add_argument("text", metavar="TEXT", help='the question, e.g. "chairs next to the table"')
    add_server_argument(parser)
    parser.add_argument("--top-k", type=int, default=20, help=f"most objects and relationships (1..{TOP_K_MAX})")
    parser.add_argument("--threshold", type=float, default=None, help="minimum similarity in [-1, 1]")
    parser.add_argument("--min-evidence", type=float, default=None,
                        help="only objects the scan backs at least this much (grounding evidence, 0..1)")
    parser.add_argument("--max-evidence", type=float, default=None,
                        help="only objects the scan backs at most this much: the doubtful ones")
    parser.add_argument("--json", action="store_true", help="print the full QueryResult as JSON")


def format_result(result: QueryResult) -> str:
    """A short human-readable table of the hits, best first."""
    lines = [f"graph {result.graph_id}: {result.total_objects} objects, {result.total_relationships} relationships match"]
    for hit in result.objects:
        x, y, z = hit.object.center
        lines.append(f"  object #{hit.object.id:<4} {hit.object.label:<24} score {hit.score:+.3f}  at ({x:.2f}, {y:.2f}, {z:.2f})")
    for hit in result.relationships:
        lines.append(f"  rel    #{hit.subject.id}->#{hit.object.id:<4} {hit.text:<40} score {hit.score:+.3f}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    try:
        request = QueryRequest(text=args.text, top_k=args.top_k, threshold=args.threshold,
                               min_evidence=args.min_evidence, max_evidence=args.max_evidence)
    except ValueError as exc:
        return report_error("query", GraphWriterError(INVALID_INPUT, str(exc).splitlines()[0]))
    try:
        with GraphWriterClient(server_url(args), api_key=default_api_key()) as client:
            result = client.query(args.graph_id, request)
    except GraphWriterError as error:
        return report_error("query", error)
    print(result.model_dump_json(indent=2) if args.json else format_result(result), file=sys.stdout)
    return EXIT_OK
