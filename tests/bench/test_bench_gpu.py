"""The GPU benchmark's code path, run on CPU with the tiny shape so the script cannot rot."""

from __future__ import annotations

import json


def test_bench_gpu_tiny_runs_every_stage(tmp_path, load_bench):
    module = load_bench("bench_gpu")
    report = module.main(["--tiny", "--voxels", "300", "--tokens", "16", "--batches", "1,2", "--batch-tokens", "16",
                          "--out", str(tmp_path)])
    written = json.loads((tmp_path / "bench_gpu.json").read_text())
    room = written["room"]
    assert written["device"] == "cpu" and written["shape"] == "tiny"
    assert 0 < room["voxels"] <= 300 and room["tokens"] > 0  # walls turned to the axes before voxelizing
    assert set(room["seconds"]) == {"voxelize", "encode", "project", "prefill", "decode_ours", "decode_hf_generate"}
    assert all(s > 0 for s in room["seconds"].values())
    assert set(written["bundled_batches"]) == {"1", "2"} and report["bundled_batches"][2]["scenes_per_s"] > 0
