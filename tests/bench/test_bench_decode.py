"""The decode benchmark's grammar-overhead path, with a tiny random model, so it cannot rot."""

from __future__ import annotations

import json


def test_bench_decode_times_constrained_and_replay_in_the_same_rounds(tmp_path, load_bench, monkeypatch):
    module = load_bench("bench_decode")
    monkeypatch.setattr(module, "RESULTS", tmp_path / "bench_decode.json")
    module.main(["--tiny", "--scenes", "1", "--grammar-only", "--rounds", "2", "--max-new-tokens", "96"])
    grammar = json.loads((tmp_path / "bench_decode_loops.json").read_text())["grammar"]
    assert grammar["rounds"] == 2 and 0 < grammar["tokens"] <= 96
    assert grammar["constrained_s"] > 0 and grammar["replay_s"] > 0
    assert abs(grammar["ratio"] - grammar["constrained_s"] / grammar["replay_s"]) < 1e-9
    assert abs(grammar["overhead_fraction"] - (grammar["ratio"] - 1)) < 1e-9
