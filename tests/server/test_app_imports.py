"""Importing the server app must not import torch or transformers.

The app is built around whatever model it is handed (``create_app(settings, model=...)``); only
loading a GraphWriter needs torch. Importing them at app import cost ten seconds of CPU before any
model was asked for. A fresh interpreter reports which heavy modules an import left loaded; the
control import shows the probe can fail.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("torch", "transformers", "llguidance", "safetensors")

PROBE = """
import importlib, json, sys
importlib.import_module(sys.argv[1])
print(json.dumps(sorted(m for m in HEAVY_NAMES if m in sys.modules)))
""".replace("HEAVY_NAMES", repr(HEAVY))


def heavy_modules_after_import(module: str) -> list[str]:
    done = subprocess.run([sys.executable, "-c", PROBE, module], capture_output=True, text=True, timeout=300,
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("module", ["graphwrit3r.server.app", "graphwrit3r.server.routes.scene_graphs"])
def test_server_app_imports_no_torch(module: str) -> None:
    assert heavy_modules_after_import(module) == []


def test_the_probe_sees_torch_when_the_model_is_imported() -> None:
    assert {"torch", "transformers"} <= set(heavy_modules_after_import("graphwrit3r.model.tiling.writer"))
