"""PLY flavours: real 3DGS and SuperSplat samples, property name variants, foreign elements."""

from __future__ import annotations

import numpy as np
import pytest

from graphwrit3r.model.io import detect_format, read_gaussians, read_point_cloud

plyfile = pytest.importorskip("plyfile")


def test_3dgs_sample_facts(samples):
    path = samples / "fruit_drops_minimal.3dgs.ply"
    assert detect_format(path) == "ply_3dgs"
    s = read_gaussians(path)
    assert len(s) == 4721
    assert s.opacity.min() == pytest.approx(0.0038, abs=5e-5)
    assert s.opacity.max() == pytest.approx(0.9971, abs=5e-5)
    assert np.median(s.scale) == pytest.approx(0.0021, abs=5e-5)
    np.testing.assert_allclose(np.linalg.norm(s.quat, axis=1), 1.0, atol=1e-5)
    assert s.rgb.min() >= 0 and s.rgb.max() <= 1
    # cross-check positions against plyfile
    v = plyfile.PlyData.read(str(path))["vertex"]
    assert len(v.properties) == 63
    np.testing.assert_array_equal(s.xyz, np.stack([v["x"], v["y"], v["z"]], axis=1))
    np.testing.assert_allclose(s.opacity, 1 / (1 + np.exp(-v["opacity"])), rtol=1e-5)


def test_supersplat_samples(samples):
    small = samples / "pc_engine_test.compressed.ply"
    assert detect_format(small) == "ply_supersplat"
    s = read_gaussians(small)
    assert len(s) == 64
    assert s.xyz[:, 0].min() >= -1.395 - 1e-3 and s.xyz[:, 0].max() <= -1.093 + 1e-3
    big = read_gaussians(samples / "guitar.compressed.ply")
    assert len(big) == 90854
    assert big.xyz[:, 0].min() == pytest.approx(-0.655, abs=2e-3)
    assert big.xyz[:, 0].max() == pytest.approx(0.822, abs=2e-3)
    for scan in (s, big):
        np.testing.assert_allclose(np.linalg.norm(scan.quat, axis=1), 1.0, atol=1e-5)
        assert np.all((scan.opacity >= 0) & (scan.opacity <= 1))
        assert np.all(scan.scale > 0)


def test_supersplat_positions_within_chunk_bounds(samples):
    path = samples / "guitar.compressed.ply"
    data = plyfile.PlyData.read(str(path))
    chunk = data["chunk"].data
    s = read_gaussians(path)
    ci = np.arange(len(s)) // 256
    for axis, name in enumerate("xyz"):
        assert np.all(s.xyz[:, axis] >= chunk[f"min_{name}"][ci] - 1e-5)
        assert np.all(s.xyz[:, axis] <= chunk[f"max_{name}"][ci] + 1e-5)


def _write(path, vertex_props, rows, fmt="binary_little_endian", before=b"", after_header=b"", after=b""):
    header = [b"ply", f"format {fmt} 1.0".encode(), b"comment made by a test"]
    header += [before] if before else []
    header += [f"element vertex {len(rows)}".encode()]
    header += [f"property {t} {n}".encode() for t, n in vertex_props]
    header += [after_header] if after_header else []
    header += [b"end_header"]
    path.write_bytes(b"\n".join(header) + b"\n" + rows.tobytes() + after)


def test_alternative_names_float64_and_extras(tmp_path):
    n = 10
    rows = np.zeros(n, [("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("quality", "<f4"),
                        ("diffuse_red", "u1"), ("diffuse_green", "u1"), ("diffuse_blue", "u1")])
    rows["x"] = np.arange(n) * 0.1
    rows["diffuse_green"] = 255
    props = [("double", "x"), ("double", "y"), ("double", "z"), ("float", "quality"),
             ("uchar", "diffuse_red"), ("uchar", "diffuse_green"), ("uchar", "diffuse_blue")]
    _write(tmp_path / "a.ply", props, rows)
    pc = read_point_cloud(tmp_path / "a.ply")
    np.testing.assert_allclose(pc.xyz[:, 0], np.arange(n) * 0.1, rtol=1e-6)
    assert pc.has_color and np.all(pc.rgb[:, 1] == 1.0) and np.all(pc.rgb[:, 0] == 0)


def test_rgb_short_names_and_float_255(tmp_path):
    rows = np.zeros(3, [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "<f4"), ("g", "<f4"), ("b", "<f4")])
    rows["r"] = [0, 127.5, 255]
    _write(tmp_path / "b.ply", [("float", n) for n in ("x", "y", "z", "r", "g", "b")], rows)
    pc = read_point_cloud(tmp_path / "b.ply")
    np.testing.assert_allclose(pc.rgb[:, 0], [0, 0.5, 1.0])
    assert any("0..255" in note for note in pc.report.notes)


def test_face_element_before_and_after_vertex(tmp_path):
    n = 6
    rows = np.zeros(n, [("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    rows["z"] = np.arange(n)
    faces = np.zeros(4, [("n", "u1"), ("idx", "<i4", (3,))])
    faces["n"] = 3
    props = [("float", "x"), ("float", "y"), ("float", "z")]
    face_decl = b"element face 4\nproperty list uchar int vertex_indices"
    _write(tmp_path / "after.ply", props, rows, after_header=face_decl, after=faces.tobytes())
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "after.ply").xyz[:, 2], np.arange(n))
    # faces first: the reader must walk the list element to find the vertex bytes
    header = b"ply\nformat binary_little_endian 1.0\n" + face_decl + b"\nelement vertex 6\n"
    header += b"".join(f"property float {a}\n".encode() for a in "xyz") + b"end_header\n"
    (tmp_path / "before.ply").write_bytes(header + faces.tobytes() + rows.tobytes())
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "before.ply").xyz[:, 2], np.arange(n))
    # non-uniform lists (a quad among triangles) take the row-walking path
    quad = np.zeros(1, [("n", "u1"), ("idx", "<i4", (4,))])
    quad["n"] = 4
    (tmp_path / "mixed.ply").write_bytes(
        header.replace(b"face 4", b"face 5") + quad.tobytes() + faces.tobytes() + rows.tobytes())
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "mixed.ply").xyz[:, 2], np.arange(n))


def test_ascii_face_element_skipped(tmp_path):
    text = (b"ply\nformat ascii 1.0\nelement face 2\nproperty list uchar int vertex_indices\n"
            b"element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
            b"3 0 1 2\n4 0 1 2 0\n0 0 0\n1 0 0\n0 1 0\n")
    (tmp_path / "a.ply").write_bytes(text)
    pc = read_point_cloud(tmp_path / "a.ply")
    np.testing.assert_array_equal(pc.xyz, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])


def test_crlf_header(tmp_path):
    rows = np.ones(2, [("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    header = b"ply\r\nformat binary_little_endian 1.0\r\nelement vertex 2\r\n"
    header += b"property float x\r\nproperty float y\r\nproperty float z\r\nend_header\r\n"
    (tmp_path / "a.ply").write_bytes(header + rows.tobytes())
    np.testing.assert_array_equal(read_point_cloud(tmp_path / "a.ply").xyz, np.ones((2, 3)))


def test_mapped_reading_returns_plain_arrays_that_outlive_the_file(tmp_path, make_splat):
    """Bodies are memory-mapped; what the reader returns is copied out (plain arrays, file deletable)."""
    from graphwrit3r.model.io import write_gaussians_ply

    splat = make_splat(3000, seed=9)
    write_gaussians_ply(tmp_path / "g.ply", splat, sh_degree=3)
    whole = read_gaussians(tmp_path / "g.ply")
    again = read_gaussians(tmp_path / "g.ply")
    (tmp_path / "g.ply").unlink()
    rows = np.zeros(700, [("x", ">f4"), ("y", ">f4"), ("z", ">f4"), ("intensity", ">f8"), ("red", "u1"),
                          ("green", "u1"), ("blue", "u1")])
    rows["x"] = np.arange(700)
    rows["blue"] = 51
    props = [("float", "x"), ("float", "y"), ("float", "z"), ("double", "intensity"), ("uchar", "red"),
             ("uchar", "green"), ("uchar", "blue")]
    _write(tmp_path / "be.ply", props, rows, fmt="binary_big_endian")
    for attr in ("xyz", "rgb", "opacity", "scale", "quat"):
        value = getattr(whole, attr)
        assert type(value) is np.ndarray and value.flags.writeable and value.dtype == np.float32
        assert not isinstance(value.base, np.memmap)
        np.testing.assert_array_equal(value, getattr(again, attr))
    np.testing.assert_allclose(whole.xyz, splat.xyz, rtol=1e-6)
    assert any("45 higher-order" in note for note in whole.report.notes)
    pc = read_point_cloud(tmp_path / "be.ply")
    np.testing.assert_array_equal(pc.xyz[:, 0], np.arange(700))
    np.testing.assert_allclose(pc.rgb[:, 2], 0.2)


@pytest.mark.parametrize("layout", [
    ("x", "y", "z", "red", "green", "blue"),  # colours end the row: the last row has no byte after them
    ("red", "green", "blue", "x", "y", "z"),
    ("x", "y", "z", "red", "green", "blue", "alpha"),
    ("x", "red", "green", "blue", "y", "z"),
])
@pytest.mark.parametrize("n", [1, 2, 257])
@pytest.mark.parametrize("fmt", ["binary_little_endian", "binary_big_endian", "ascii"])
def test_uchar_colours_handed_over_as_the_file_bytes(tmp_path, layout, n, fmt):
    order = ">" if fmt == "binary_big_endian" else "<"
    rows = np.zeros(n, [(name, "u1" if name in ("red", "green", "blue", "alpha") else order + "f4") for name in layout])
    rng = np.random.default_rng(n)
    for name in layout:
        rows[name] = rng.integers(0, 256, n) if name in ("red", "green", "blue", "alpha") else rng.normal(size=n)
    path = tmp_path / "c.ply"
    props = [("uchar" if rows.dtype[name].kind == "u" else "float", name) for name in layout]
    if fmt == "ascii":
        header = ["ply", "format ascii 1.0", f"element vertex {n}", *(f"property {t} {p}" for t, p in props), "end_header"]
        body = "\n".join(" ".join(str(row[name]) for name in layout) for row in rows)
        path.write_text("\n".join(header) + "\n" + body + "\n")
    else:
        _write(path, props, rows, fmt=fmt)
    pc = read_point_cloud(path)
    stored = np.stack([rows["red"], rows["green"], rows["blue"]], axis=1)
    np.testing.assert_array_equal(pc.xyz, np.stack([rows["x"], rows["y"], rows["z"]], axis=1).astype(np.float32))
    assert pc.rgb_as_stored.dtype == np.uint8
    np.testing.assert_array_equal(pc.rgb_as_stored, stored)
    assert pc.rgb.dtype == np.float32 and pc.rgb.flags.c_contiguous
    np.testing.assert_array_equal(pc.rgb, np.multiply(stored, np.float32(1 / 255), dtype=np.float32))
