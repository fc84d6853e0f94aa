"""The ``graphwrit3r`` command line.

Each subcommand lives in the module that owns its work and exposes two functions,
``add_arguments(parser)`` and ``run(args) -> int``. Modules are imported only when their
subcommand runs, so ``graphwrit3r --version`` stays instant. Errors follow one convention for
every command (``graphwrit3r/cli_output.py``; exit codes in docs/cli.md).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from collections.abc import MutableMapping

from graphwrit3r import __version__
from graphwrit3r.cli_output import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    INTERNAL_CODE,
    INTERRUPTED_CODE,
    USAGE_CODE,
    CommandParser,
    report,
    silence_stdout_after_broken_pipe,
)

VERSION_TEXT = f"graphwrit3r {__version__}"

# subcommand -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "inspect": ("graphwrit3r.model.io.inspect_cli", "Read a scan file and print what it holds as JSON."),
    "infer": ("graphwrit3r.infer_cli", "Run the model on a scan and write the scene graph JSON."),
    "serve": ("graphwrit3r.server.serve_cli", "Start the HTTP inference server."),
    "synth": ("graphwrit3r.model.synth.cli", "Write procedurally generated scenes to disk."),
    "train": ("graphwrit3r.model.training.cli", "Train a model from a config."),
    "eval": ("graphwrit3r.model.evaluation.cli", "Evaluate a model on a dataset directory."),
    "query": ("graphwrit3r.clients.cli_query", "Query a stored scene graph on a server in plain words."),
    "export": ("graphwrit3r.clients.cli_export", "Export a stored scene graph from a server."),
    "list": ("graphwrit3r.clients.cli_list", "List the scene graphs stored on a server."),
    "delete": ("graphwrit3r.clients.cli_delete", "Delete stored scene graphs from a server."),
}


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="graphwrit3r", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=VERSION_TEXT)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_module, help_text) in COMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


# Set before a command imports torch (OpenMP reads it once, when torch loads); a value the user set wins.
# Why passive: OpenMP threads that spin while they wait hold a core that the other thread of the
# same parallel region needs whenever another process is busy too, and the encoder's many short
# regions then take ~15x as long (bench figures in docs/speed.md); on an idle machine sleeping
# costs a few percent.
THREADING_DEFAULTS = {"OMP_WAIT_POLICY": "PASSIVE"}


def apply_threading_defaults(environ: MutableMapping[str, str] = os.environ) -> None:
    """Fill in ``THREADING_DEFAULTS`` for any variable the environment does not set."""
    for name, value in THREADING_DEFAULTS.items():
        environ.setdefault(name, value)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    apply_threading_defaults()
    command = argv[0] if argv and argv[0] in COMMANDS else ""
    try:
        return _dispatch(argv)
    except BrokenPipeError:
        return silence_stdout_after_broken_pipe()
    except KeyboardInterrupt:
        return report(command, INTERRUPTED_CODE, "interrupted", EXIT_INTERRUPTED)
    except Exception as exc:  # the last resort: still one JSON line, after the traceback for a bug report
        traceback.print_exc()
        return report(command, INTERNAL_CODE, f"{type(exc).__name__}: {exc}", EXIT_FAILED)


def _dispatch(argv: list[str]) -> int:
    parser = build_parser()
    if not argv or argv[0] not in COMMANDS:
        parser.parse_args(argv)  # handles --version / --help / unknown command
        parser.print_help(sys.stderr)
        return report("", USAGE_CODE, "no command given", EXIT_USAGE)
    name, rest = argv[0], argv[1:]
    module_name, help_text = COMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            return report(name, "command_unavailable", "not available in this build", EXIT_USAGE)
        raise
    sub_parser = CommandParser(prog=f"graphwrit3r {name}", description=help_text)
    sub_parser.add_argument("--version", action="version", version=VERSION_TEXT)
    module.add_arguments(sub_parser)
    args = sub_parser.parse_args(rest)
    code = int(module.run(args) or 0)
    sys.stdout.flush()  # a closed pipe shows up here for small outputs; caught above
    return code
