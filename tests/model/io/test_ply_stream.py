"""The chunked binary PLY path against plyfile (an independent reader), across chunk boundaries."""

from __future__ import annotations

import numpy as np
import pytest

from graphwrit3r.model.io import ply_stream, read_scan
from graphwrit3r.model.io.ply_header import parse_ply_header
from graphwrit3r.model.io.ply_stream import (
    gaussians_layout,
    overlapping_writes_in_order,
    point_cloud_layout,
    stream_gaussians,
    stream_point_cloud,
)
from graphwrit3r.model.io.splat_math import dc_to_rgb, normalize_quat, sigmoid
from graphwrit3r.model.io.types import ScanFormatError

plyfile = pytest.importorskip("plyfile")

CHUNK = 7
# one row, less than / exactly / just over one chunk, and a count that is not a multiple of it
COUNTS = [1, CHUNK - 1, CHUNK, CHUNK + 1, 3 * CHUNK + 2]
SPLAT_FIELDS = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "f_rest_0", "opacity",
                "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]


def _write(path, rows: np.ndarray) -> None:
    plyfile.PlyData([plyfile.PlyElement.describe(rows, "vertex")], byte_order="<").write(str(path))


def _cloud_rows(n: int, seed: int, normals: bool) -> np.ndarray:
    rng = np.random.default_rng(seed)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")]
    if normals:
        fields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    rows = np.zeros(n, fields)
    for name, code in fields:  # every byte random, so a misplaced copy cannot go unnoticed
        rows[name] = rng.integers(0, 256, n) if code == "u1" else rng.normal(size=n) * 10
    return rows


def _splat_rows(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows = np.zeros(n, [(name, "<f4") for name in SPLAT_FIELDS])
    for name in SPLAT_FIELDS:
        rows[name] = rng.normal(size=n) * 3
    rows["scale_0"][::3] = 100.0  # exp overflows to inf
    for name in ("rot_0", "rot_1", "rot_2", "rot_3"):
        rows[name][1::4] = 0.0  # zero-length rotations become identity
    rows["opacity"][2::5] = np.nan
    return rows


def _header(path):
    header = parse_ply_header(path.read_bytes()[:4096])
    return header, header.element("vertex")


def _stack(v, names) -> np.ndarray:
    return np.stack([np.asarray(v[name]) for name in names], axis=1)


@pytest.mark.parametrize("n", COUNTS)
@pytest.mark.parametrize("normals", [False, True])
def test_streamed_point_cloud_equals_plyfile_across_chunk_boundaries(tmp_path, n, normals):
    path = tmp_path / "c.ply"
    _write(path, _cloud_rows(n, seed=n, normals=normals))
    header, vertex = _header(path)
    layout = point_cloud_layout(vertex, header.encoding)
    assert layout is not None
    cloud = stream_point_cloud(path, vertex, header.header_bytes, layout, chunk_rows=CHUNK)
    v = plyfile.PlyData.read(str(path))["vertex"]
    np.testing.assert_array_equal(cloud.xyz, _stack(v, "xyz"))
    np.testing.assert_array_equal(cloud.rgb_as_stored, _stack(v, ("red", "green", "blue")))
    assert cloud.xyz.flags.c_contiguous and cloud.xyz.dtype == np.float32 and cloud.rgb_as_stored.dtype == np.uint8
    if normals:
        np.testing.assert_array_equal(cloud.normals, _stack(v, ("nx", "ny", "nz")))
    else:
        assert cloud.normals is None
    assert cloud.report.count == n


@pytest.mark.parametrize("n", COUNTS)
def test_streamed_gaussians_equal_plyfile_with_the_shared_activations(tmp_path, n):
    path = tmp_path / "g.ply"
    _write(path, _splat_rows(n, seed=n))
    header, vertex = _header(path)
    layout = gaussians_layout(vertex, header.encoding)
    assert layout is not None
    splat = stream_gaussians(path, vertex, header.header_bytes, layout, n_sh_rest=1, chunk_rows=CHUNK)
    v = plyfile.PlyData.read(str(path))["vertex"]
    quat, n_bad = normalize_quat(_stack(v, ("rot_0", "rot_1", "rot_2", "rot_3")))
    with np.errstate(over="ignore"):
        scale = np.exp(_stack(v, ("scale_0", "scale_1", "scale_2")))
    # bit for bit: the chunked arithmetic is the whole-array arithmetic
    np.testing.assert_array_equal(splat.xyz, _stack(v, "xyz"))
    np.testing.assert_array_equal(splat.rgb, dc_to_rgb(_stack(v, ("f_dc_0", "f_dc_1", "f_dc_2"))))
    np.testing.assert_array_equal(splat.opacity, sigmoid(np.asarray(v["opacity"])))
    np.testing.assert_array_equal(splat.scale, scale)
    np.testing.assert_array_equal(splat.quat, quat)
    notes = " ".join(splat.report.notes)
    assert "1 higher-order SH" in notes and (f"{n_bad} zero-length" in notes) == (n_bad > 0)


@pytest.mark.parametrize("n", [1, 3 * CHUNK + 2])
def test_read_scan_takes_the_streamed_path_and_agrees_with_plyfile(tmp_path, n):
    path = tmp_path / "c.ply"
    rows = _cloud_rows(n, seed=1, normals=False)
    _write(path, rows)
    cloud = read_scan(path)
    np.testing.assert_array_equal(cloud.xyz, _stack(rows, "xyz"))
    np.testing.assert_array_equal(cloud.rgb_as_stored, _stack(rows, ("red", "green", "blue")))
    assert cloud.rgb.dtype == np.float32 and cloud.rgb.flags.c_contiguous


@pytest.mark.parametrize("keep_rows", [0.5, CHUNK + 0.5, 2 * CHUNK + 3])
def test_a_file_truncated_mid_chunk_is_ply_truncated(tmp_path, keep_rows):
    path = tmp_path / "c.ply"
    rows = _cloud_rows(3 * CHUNK + 2, seed=2, normals=False)
    _write(path, rows)
    header, vertex = _header(path)
    layout = point_cloud_layout(vertex, header.encoding)
    path.write_bytes(path.read_bytes()[: header.header_bytes + int(keep_rows * rows.itemsize)])
    with pytest.raises(ScanFormatError) as checked:
        read_scan(path)  # caught from the size, before any row is read
    assert checked.value.code == "ply_truncated"
    with pytest.raises(ScanFormatError) as streamed:  # as if the file shrank after its size was checked
        stream_point_cloud(path, vertex, header.header_bytes, layout, chunk_rows=CHUNK)
    assert streamed.value.code == "ply_truncated"


def test_layouts_the_stream_does_not_handle_are_left_to_the_general_reader(tmp_path):
    rows = np.zeros(3, [("x", "<f8"), ("y", "<f8"), ("z", "<f8")])
    path = tmp_path / "d.ply"
    _write(path, rows)
    header, vertex = _header(path)
    assert point_cloud_layout(vertex, header.encoding) is None
    big = tmp_path / "be.ply"
    plyfile.PlyData([plyfile.PlyElement.describe(_cloud_rows(3, 0, False), "vertex")], byte_order=">").write(str(big))
    header, vertex = _header(big)
    assert point_cloud_layout(vertex, header.encoding) is None
    np.testing.assert_array_equal(read_scan(big).xyz, _stack(_cloud_rows(3, 0, False), "xyz"))


def test_vertex_rows_after_other_elements_are_found_and_read_as_plyfile_reads_them(tmp_path):
    n = 2 * CHUNK + 3
    camera = np.zeros(2, [("fx", "<f4"), ("fy", "<f4")])
    faces = np.array([([0, 1, 2],), ([1, 2, 3, 4],)], dtype=[("vertex_indices", "O")])
    path = tmp_path / "mixed.ply"
    plyfile.PlyData([plyfile.PlyElement.describe(faces, "face", len_types={"vertex_indices": "u1"},
                                                 val_types={"vertex_indices": "i4"}),
                     plyfile.PlyElement.describe(camera, "camera"),
                     plyfile.PlyElement.describe(_cloud_rows(n, seed=5, normals=True), "vertex")],
                    byte_order="<").write(str(path))
    cloud = read_scan(path)
    v = plyfile.PlyData.read(str(path))["vertex"]
    np.testing.assert_array_equal(cloud.xyz, _stack(v, "xyz"))
    np.testing.assert_array_equal(cloud.normals, _stack(v, ("nx", "ny", "nz")))
    np.testing.assert_array_equal(cloud.rgb_as_stored, _stack(v, ("red", "green", "blue")))


def test_many_chunks_of_splats_match_the_whole_array_activations_bit_for_bit(tmp_path):
    path = tmp_path / "many.ply"
    rows = _splat_rows(60_000, seed=9)
    _write(path, rows)
    header, vertex = _header(path)
    splat = stream_gaussians(path, vertex, header.header_bytes, gaussians_layout(vertex, header.encoding))
    quat, _ = normalize_quat(_stack(rows, ("rot_0", "rot_1", "rot_2", "rot_3")))
    np.testing.assert_array_equal(splat.quat, quat)
    np.testing.assert_array_equal(splat.opacity, sigmoid(rows["opacity"]))
    np.testing.assert_array_equal(splat.rgb, dc_to_rgb(_stack(rows, ("f_dc_0", "f_dc_1", "f_dc_2"))))


def test_this_numpy_writes_overlapping_items_in_order_so_the_fast_gather_is_used():
    assert overlapping_writes_in_order()


@pytest.mark.parametrize("n", [1, CHUNK + 1, 3 * CHUNK + 2])
def test_a_numpy_that_reorders_overlapping_writes_gets_the_exact_width_copy(tmp_path, monkeypatch, n):
    monkeypatch.setattr(ply_stream, "overlapping_writes_in_order", lambda: False)
    path = tmp_path / "c.ply"
    _write(path, _cloud_rows(n, seed=100 + n, normals=True))
    header, vertex = _header(path)
    cloud = stream_point_cloud(path, vertex, header.header_bytes, point_cloud_layout(vertex, header.encoding),
                               chunk_rows=CHUNK)
    v = plyfile.PlyData.read(str(path))["vertex"]
    np.testing.assert_array_equal(cloud.xyz, _stack(v, "xyz"))
    np.testing.assert_array_equal(cloud.normals, _stack(v, ("nx", "ny", "nz")))
