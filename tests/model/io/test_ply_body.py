"""ASCII PLY bodies: strict row widths, chunked parsing with bounded memory, one header parse per read."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from graphwrit3r.model.io import PointCloud, ReadLimits, ScanFormatError, read_point_cloud, read_scan
from graphwrit3r.model.io import read as read_module
from graphwrit3r.model.io.ply_body import read_ascii_elements
from graphwrit3r.model.io.ply_header import parse_ply_header
from graphwrit3r.model.io.ply_write import write_point_cloud_ply
from graphwrit3r.server.hostile_files import ply_ascii_wrong_width

XYZ = b"ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\nend_header\n"


def _error(path) -> ScanFormatError:
    with pytest.raises(ScanFormatError) as err:
        read_scan(path)
    return err.value


@pytest.mark.parametrize(("body", "row"), [(b"1 2 3\n4 5 6 7\n7 8 9\n", 1), (b"1 2 3\n4 5 6\n7 8\n", 2)])
def test_a_row_of_the_wrong_width_is_count_mismatch_not_reflowed(tmp_path, body, row):
    path = tmp_path / "a.ply"
    path.write_bytes(XYZ % 3 + body)
    err = _error(path)
    assert err.code == "count_mismatch"
    assert err.details["row"] == row and err.details["expected_values"] == 3


def test_every_row_too_wide_is_refused_even_when_the_value_total_fits(tmp_path):
    # 4 rows x 3 values would re-flow into exactly 4 x 3 under the old token-counting parser
    path = tmp_path / "a.ply"
    path.write_bytes(XYZ % 4 + b"1 2 3 4\n5 6 7 8\n9 10 11 12\n")
    assert _error(path).code == "count_mismatch"
    (tmp_path / "b.ply").write_bytes(ply_ascii_wrong_width(50))
    assert _error(tmp_path / "b.ply").code == "count_mismatch"


def test_a_count_the_body_cannot_hold_is_truncated_without_allocating_for_it(tmp_path):
    path = tmp_path / "a.ply"
    path.write_bytes(XYZ % 90_000_000 + b"1 2 3\n")
    tracemalloc.start()
    try:
        err = _error(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert err.code == "ply_truncated"
    assert peak < 1 << 20


def _cloud(n: int) -> PointCloud:
    rng = np.random.default_rng(3)
    return PointCloud(xyz=rng.random((n, 3), dtype=np.float32) * 5, rgb=rng.random((n, 3), dtype=np.float32))


def test_rows_spanning_chunks_read_the_same_as_one_chunk(tmp_path):
    path = tmp_path / "a.ply"
    write_point_cloud_ply(path, _cloud(500), binary=False)
    text = path.read_bytes()
    path.write_bytes(text.replace(b"end_header\n", b"end_header\n\n  \n").replace(b"\n1", b"\n\n1"))  # blank lines
    header = parse_ply_header(path.read_bytes())
    size = path.stat().st_size
    whole = read_ascii_elements(path, header, {"vertex"}, size, chunk_bytes=1 << 20)["vertex"]
    for chunk in (7, 64, 1000):
        np.testing.assert_array_equal(read_ascii_elements(path, header, {"vertex"}, size, chunk_bytes=chunk)["vertex"],
                                      whole)
    np.testing.assert_allclose(read_point_cloud(path).xyz, _cloud(500).xyz, atol=1e-5)


def test_ascii_read_memory_is_bounded_by_its_working_size_not_the_file(tmp_path):
    """The old parser held ~25x the file in Python objects; now: the rows plus one chunk."""
    n = 100_000
    path = tmp_path / "a.ply"
    write_point_cloud_ply(path, _cloud(n), binary=False)
    tracemalloc.start()
    try:
        cloud = read_point_cloud(path, limits=ReadLimits(max_points=10 * n))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    working = n * (3 * 4 + 3 * 1) + cloud.xyz.nbytes + cloud.rgb.nbytes  # parsed rows + the arrays returned
    assert peak <= 2 * working, f"peak {peak} for a working size of {working} (file {path.stat().st_size})"


def test_the_header_is_parsed_once_per_read(tmp_path, monkeypatch):
    path = tmp_path / "a.ply"
    write_point_cloud_ply(path, _cloud(50), binary=False)
    calls = []
    real = read_module.parse_ply_header
    monkeypatch.setattr(read_module, "parse_ply_header", lambda *a, **k: calls.append(1) or real(*a, **k))
    read_point_cloud(path)
    read_scan(path)
    assert len(calls) == 2
