"""What the remote CLI commands share: the ``--server`` flag, the exit code of a client error, output."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from graphwrit3r.cli_output import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_NOT_FOUND,
    EXIT_OK,
    EXIT_SERVER,
    EXIT_UNAUTHORIZED,
    EXIT_USAGE,
    report,
)

from .config import SERVER_ENV, default_server_url
from .errors import (
    BAD_RESPONSE,
    CONNECTION_FAILED,
    INVALID_INPUT,
    TIMEOUT,
    GraphWriterError,
    JobFailedError,
)

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_NOT_FOUND", "EXIT_OK", "EXIT_SERVER", "EXIT_UNAUTHORIZED", "EXIT_USAGE"]

_TRANSPORT_CODES = (CONNECTION_FAILED, TIMEOUT, BAD_RESPONSE)
_BAD_INPUT_STATUSES = (400, 409, 413, 415, 422)


def add_server_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--server",
        default=None,
        metavar="URL",
        help=f"GraphWrit3R server (default: ${SERVER_ENV} or {default_server_url()})",
    )


def server_url(args: argparse.Namespace) -> str:
    return (getattr(args, "server", None) or default_server_url()).rstrip("/")


def exit_code(error: GraphWriterError) -> int:
    """The documented exit code (docs/cli.md) of a client error."""
    if isinstance(error, JobFailedError):  # the upload was taken; the job's own code says why it failed
        return EXIT_FAILED
    if error.code in _TRANSPORT_CODES:
        return EXIT_SERVER
    if error.code == INVALID_INPUT:
        return EXIT_BAD_INPUT
    status = error.status
    if status == 404:
        return EXIT_NOT_FOUND
    if status in (401, 403):
        return EXIT_UNAUTHORIZED
    if status in _BAD_INPUT_STATUSES:
        return EXIT_BAD_INPUT
    if status is not None and (status >= 500 or status == 429):
        return EXIT_SERVER
    return EXIT_FAILED


def report_error(command: str, error: GraphWriterError) -> int:
    """Print ``error`` by the convention of ``graphwrit3r/cli_output.py``; return its exit code."""
    return report(command, error.code, error.message, exit_code(error), error.details, error.status)


def write_output(data: bytes, out_path: str | Path | None) -> None:
    """Write to ``out_path``, or to stdout when it is None or ``-``. Parent folders are created."""
    if out_path is None or str(out_path) == "-":
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
        return
    path = Path(out_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    tmp.replace(path)  # never leave a half-written file under the real name
