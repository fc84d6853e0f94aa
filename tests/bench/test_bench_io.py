"""The IO benchmark on a small file, so its turned rounds and both PLY layouts cannot rot."""

from __future__ import annotations

import json


def test_bench_io_times_both_layouts_against_fromfile_in_the_same_rounds(tmp_path, load_bench, monkeypatch):
    module = load_bench("bench_io")
    monkeypatch.setattr(module, "RESULTS", tmp_path / "bench_io.json")
    module.main(["--points", "20000", "--repeats", "2"])
    result = json.loads((tmp_path / "bench_io.json").read_text())
    assert set(result["ply"]) == {"point_cloud", "3dgs"}
    for table in result["ply"].values():
        rows = {row["name"]: row for row in table["readers"]}
        assert rows["numpy.fromfile (structured, no conversion)"]["ratio_vs_fromfile"] == 1.0
        ours = rows["graphwrit3r read_scan"]
        assert ours["seconds"] > 0 and ours["ratio_vs_fromfile"] > 0
    cloud_rows = {r["name"]: r for r in result["ply"]["point_cloud"]["readers"]}
    assert "memory map + blocks, rgb kept uint8 (floor)" in cloud_rows
    assert cloud_rows["read_scan + first .rgb read (float colours)"]["median_round_ratio"] > 0
    for table in result["ply"].values():
        assert table["readers"][0]["median_round_ratio"] == 1.0
    assert result["voxelize"]["cells"] > 0
