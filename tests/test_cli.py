"""The error convention every ``graphwrit3r`` command shares, through real ``python -m graphwrit3r`` processes.

stdout holds only results; a failure ends stderr with one JSON ``{"error": ...}`` line and exits
with the documented code (graphwrit3r/cli_output.py, docs/cli.md).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from graphwrit3r import __version__
from graphwrit3r.cli_output import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_USAGE, USAGE_CODE


def graphwrit3r(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "graphwrit3r", *args], capture_output=True, text=True, timeout=timeout)


def last_error(stderr: str) -> dict:
    body = json.loads(stderr.strip().splitlines()[-1])
    assert set(body) == {"error"} and body["error"]["message"]
    return body["error"]


@pytest.mark.parametrize("argv", [["--version"], ["inspect", "--version"], ["list", "--version"]])
def test_version_everywhere(argv: list[str]) -> None:
    done = graphwrit3r(*argv)
    assert (done.returncode, done.stdout.strip(), done.stderr) == (0, f"graphwrit3r {__version__}", "")


@pytest.mark.parametrize(
    "argv",
    [[], ["no-such-command"], ["inspect"], ["inspect", "x.ply", "--no-such-flag"], ["delete"],
     ["list", "--limit", "many"]],
)
def test_usage_errors_exit_2_with_a_json_line(argv: list[str]) -> None:
    done = graphwrit3r(*argv)
    assert done.returncode == EXIT_USAGE and done.stdout == ""
    assert last_error(done.stderr)["code"] == USAGE_CODE
    assert "usage: graphwrit3r" in done.stderr  # and the usage line for people


def test_bad_scan_is_bad_input_for_inspect_and_infer(tmp_path: Path) -> None:
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\n")
    for command in ("inspect", "infer"):
        done = graphwrit3r(command, str(bad))
        assert done.returncode == EXIT_BAD_INPUT, (command, done.stderr)
        assert done.stdout == "" and last_error(done.stderr)["code"] == "ply_header_invalid"
        assert f"graphwrit3r {command}: error [ply_header_invalid]" in done.stderr


def test_bad_value_of_a_flag_is_usage(small_ply: Path) -> None:
    done = graphwrit3r("inspect", str(small_ply), "--max-points", "0")
    assert done.returncode == EXIT_USAGE and last_error(done.stderr)["code"] == "invalid_argument"


def test_a_closed_pipe_ends_quietly(small_ply: Path) -> None:
    """``graphwrit3r inspect f | head -c0``: the reader is gone before the write; no traceback, exit 141."""
    proc = subprocess.Popen([sys.executable, "-m", "graphwrit3r", "inspect", str(small_ply)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # long before the child has imported anything
    stderr = proc.stderr.read().decode()
    assert proc.wait(120) == EXIT_BROKEN_PIPE
    assert "Traceback" not in stderr and "BrokenPipeError" not in stderr


def test_threading_defaults_fill_in_only_what_the_environment_leaves_unset():
    from graphwrit3r.cli import THREADING_DEFAULTS, apply_threading_defaults

    empty: dict[str, str] = {}
    apply_threading_defaults(empty)
    assert empty == THREADING_DEFAULTS and empty["OMP_WAIT_POLICY"] == "PASSIVE"
    chosen = {"OMP_WAIT_POLICY": "ACTIVE"}
    apply_threading_defaults(chosen)
    assert chosen == {"OMP_WAIT_POLICY": "ACTIVE"}


def test_every_command_runs_with_the_threading_defaults(monkeypatch, capsys):
    import os

    from graphwrit3r import cli

    monkeypatch.setenv("OMP_WAIT_POLICY", "unset-below")  # so teardown puts back whatever was there
    monkeypatch.delenv("OMP_WAIT_POLICY")
    cli.main([])  # no command: usage, after the defaults are in place for whatever a command imports
    capsys.readouterr()
    assert os.environ["OMP_WAIT_POLICY"] == "PASSIVE"
