"""The end-to-end benchmark's code path, with a tiny random model and a small room, so it cannot rot."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench"


def test_bench_e2e_tiny_times_warm_room_and_cold_start(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    spec = importlib.util.spec_from_file_location("bench_e2e", BENCH / "bench_e2e.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "bench_e2e", module)
    spec.loader.exec_module(module)
    report = module.main(["--tiny", "--points", "3000", "--rounds", "1", "--cold-rounds", "1",
                          "--max-new-tokens", "64", "--out", str(tmp_path)])
    written = json.loads((tmp_path / "bench_e2e.json").read_text())
    assert 0 < written["points"] <= 3000 and written["model"] == report["model"]
    for name in ("default", "baseline"):
        warm = written["warm"][name]
        assert warm["seconds"] > 0
        assert {"voxelize", "encode", "decode"} <= set(warm["stages_ms"])
    cold = written["cold"]
    assert set(cold["seconds"]) == {"python -c 'import torch'", "first request"}
    assert all(s > 0 for s in cold["seconds"].values())
    assert set(cold["stages_s"]) == {"import_torch", "import_graphwrit3r_model", "from_pretrained", "first_generate"}
