"""How every ``graphwrit3r`` command reports failure: one exit-code table and one JSON error line.

A failing command prints a line for people, then, as the LAST line of stderr, a JSON object
``{"error": {"code", "message", "details"?, "status"?}}`` for scripts. stdout carries only the
command's result, so ``graphwrit3r ... | jq`` never sees an error body. The table is in
docs/cli.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any, NoReturn

EXIT_OK = 0
EXIT_FAILED = 1  # the work itself failed: a job failed or was cancelled, or an unexpected error
EXIT_USAGE = 2  # bad command line (unknown flag, missing argument); argparse's own code
EXIT_BAD_INPUT = 3  # a file, option or text the command was given cannot be used
EXIT_SERVER = 4  # no usable answer: unreachable, timed out, unreadable, or a 5xx / busy server
EXIT_NOT_FOUND = 5  # the server has no such graph or job
EXIT_UNAUTHORIZED = 6  # the server refused the API key (401 / 403)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT), as shells report it
EXIT_BROKEN_PIPE = 141  # the reader of stdout went away (128 + SIGPIPE), as `head` makes other tools end

USAGE_CODE = "usage"
INTERNAL_CODE = "internal_error"
INTERRUPTED_CODE = "interrupted"


def report(
    command: str,
    code: str,
    message: str,
    exit_code: int,
    details: dict[str, Any] | None = None,
    status: int | None = None,
) -> int:
    """Print the error (a line for people, then the JSON line) on stderr; return ``exit_code``."""
    body: dict[str, Any] = {"code": code, "message": message}
    if details:
        body["details"] = details
    if status is not None:
        body["status"] = status
    prefix = f"graphwrit3r {command}" if command else "graphwrit3r"
    try:
        print(f"{prefix}: error [{code}]: {message}", file=sys.stderr)
        print(json.dumps({"error": body}, default=str), file=sys.stderr, flush=True)
    except (BrokenPipeError, ValueError):  # stderr itself is gone: the exit code still says it
        pass
    return exit_code


class CommandParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors follow the convention (usage text, then the JSON line, exit 2)."""

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        command = self.prog.removeprefix("graphwrit3r").strip()
        sys.exit(report(command, USAGE_CODE, message, EXIT_USAGE))


def silence_stdout_after_broken_pipe() -> int:
    """After a BrokenPipeError on stdout: point stdout at /dev/null so the exit flush cannot fail again.

    Python ignores SIGPIPE (sockets need it ignored, so the server must not restore it), so a closed
    pipe surfaces as BrokenPipeError; this is the recipe from the ``signal`` module's docs.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return EXIT_BROKEN_PIPE
