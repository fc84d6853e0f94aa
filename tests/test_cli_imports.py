"""Commands that need no model must not import torch or transformers.

Importing them costs seconds of cold start (tens of seconds on a loaded machine), so ``--help``,
the client commands, ``inspect`` and ``synth`` stay free of them. Each command runs in a fresh
interpreter through ``runpy`` exactly as ``python -m graphwrit3r`` runs it; the interpreter then
reports which heavy modules ended up in ``sys.modules``. A control command that does load the
model shows the probe can fail.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from graphwrit3r.cli import COMMANDS

HEAVY = ("torch", "transformers", "llguidance", "safetensors")

PROBE = """
import json, runpy, sys
report, argv = sys.argv[1], sys.argv[2:]
sys.argv = ["graphwrit3r", *argv]
code = 0
try:
    runpy.run_module("graphwrit3r", run_name="__main__")
except SystemExit as exc:
    code = exc.code
with open(report, "w") as out:
    json.dump({"code": code, "loaded": sorted(m for m in HEAVY_NAMES if m in sys.modules)}, out)
""".replace("HEAVY_NAMES", repr(HEAVY))

DEAD_SERVER = "http://127.0.0.1:9"  # the discard port: nothing listens, the connection is refused at once


def heavy_modules(tmp_path: Path, *argv: str) -> tuple[object, list[str]]:
    """Exit code of ``graphwrit3r *argv`` and the heavy modules it imported."""
    report = tmp_path / "report.json"
    subprocess.run([sys.executable, "-c", PROBE, str(report), *argv], capture_output=True, text=True,
                   timeout=180, check=False)
    body = json.loads(report.read_text())
    return body["code"], body["loaded"]


@pytest.mark.parametrize("argv", [["--help"], *([name, "--help"] for name in COMMANDS)])
def test_help_imports_no_torch(tmp_path: Path, argv: list[str]) -> None:
    code, loaded = heavy_modules(tmp_path, *argv)
    assert (code, loaded) == (0, [])


@pytest.mark.parametrize("argv", [
    ["export", "--server", DEAD_SERVER, "some-graph"],
    ["query", "--server", DEAD_SERVER, "some-graph", "chairs near the bed"],
    ["list", "--server", DEAD_SERVER],
    ["delete", "--server", DEAD_SERVER, "some-graph"],
])
def test_client_commands_import_no_torch(tmp_path: Path, argv: list[str]) -> None:
    code, loaded = heavy_modules(tmp_path, *argv)
    assert code not in (0, None)  # it really ran and reached for the (absent) server
    assert loaded == []


def test_scan_commands_import_no_torch(tmp_path: Path, small_ply: Path) -> None:
    assert heavy_modules(tmp_path, "inspect", str(small_ply)) == (0, [])
    assert heavy_modules(tmp_path, "infer", str(small_ply), "--server", DEAD_SERVER)[1] == []
    code, loaded = heavy_modules(tmp_path, "synth", "--split", "test", "--count", "1", "--quiet",
                                 "--out", str(tmp_path / "scenes"))
    assert (code, loaded) == (0, [])
    assert sorted(p.name for p in (tmp_path / "scenes").iterdir())[0].startswith("synth-test-000000")


def test_the_probe_sees_torch_when_a_command_loads_the_model(tmp_path: Path, small_ply: Path) -> None:
    code, loaded = heavy_modules(tmp_path, "infer", str(small_ply), "--model", str(tmp_path / "no-such-model"))
    assert code != 0
    assert {"torch", "transformers"} <= set(loaded)
