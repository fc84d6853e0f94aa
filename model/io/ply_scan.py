"""Turning parsed PLY elements into ``PointCloud`` / ``GaussianSplat``.

Three PLY flavours are told apart by their properties: a SuperSplat compressed PLY has a
``chunk`` element and ``packed_*`` vertex properties; an INRIA 3DGS PLY has ``f_dc_0``,
``opacity``, ``scale_0`` and ``rot_0``; anything else with x/y/z is a point cloud. All return
coordinates as stored in the file (no frame conversion).
"""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.io.errors import ScanErrorCode, scan_error
from graphwrit3r.model.io.ply_header import PlyHeader
from graphwrit3r.model.io.splat_math import dc_to_rgb, normalize_quat, sigmoid
from graphwrit3r.model.io.types import GaussianSplat, PointCloud, ReadReport

FORMAT_PLY_POINT_CLOUD = "ply_point_cloud"
FORMAT_PLY_3DGS = "ply_3dgs"
FORMAT_PLY_SUPERSPLAT = "ply_supersplat"

COLOR_NAME_SETS: tuple[tuple[str, str, str], ...] = (
    ("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"),
)
NORMAL_NAMES = ("nx", "ny", "nz")
GAUSSIAN_PROPERTIES = ("f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
                       "rot_0", "rot_1", "rot_2", "rot_3")
PACKED_PROPERTIES = ("packed_position", "packed_rotation", "packed_scale", "packed_color")
CHUNK_BOUNDS = ("min_x", "min_y", "min_z", "max_x", "max_y", "max_z",
                "min_scale_x", "min_scale_y", "min_scale_z", "max_scale_x", "max_scale_y", "max_scale_z")
CHUNK_COLOR = ("min_r", "min_g", "min_b", "max_r", "max_g", "max_b")
SUPERSPLAT_CHUNK_SIZE = 256


def classify_ply(header: PlyHeader) -> str:
    """Stable format name of a PLY from its header alone."""
    vertex = header.element("vertex")
    names = set(vertex.property_names()) if vertex else set()
    if header.element("chunk") is not None and names.issuperset(PACKED_PROPERTIES):
        return FORMAT_PLY_SUPERSPLAT
    if names.issuperset(GAUSSIAN_PROPERTIES):
        return FORMAT_PLY_3DGS
    return FORMAT_PLY_POINT_CLOUD


def needed_elements(fmt: str) -> set[str]:
    return {"chunk", "vertex"} if fmt == FORMAT_PLY_SUPERSPLAT else {"vertex"}


def count_sh_rest(header: PlyHeader) -> int:
    vertex = header.element("vertex")
    return sum(1 for name in (vertex.property_names() if vertex else []) if name.startswith("f_rest_"))


def _require(rows: np.ndarray, names: tuple[str, ...], what: str) -> None:
    missing = [n for n in names if n not in (rows.dtype.names or ())]
    if missing:
        raise scan_error(ScanErrorCode.MISSING_PROPERTY, f"{what} lacks properties {missing}", missing=missing)


def _columns(rows: np.ndarray, names: tuple[str, ...] | list[str]) -> np.ndarray:
    """[N, len(names)] float32 (no per-row Python); adjacent same-typed fields take the fast path."""
    block = _adjacent_block(rows, names)
    if block is not None:
        return block if block.dtype == np.float32 else block.astype(np.float32)
    out = np.empty((rows.shape[0], len(names)), np.float32)
    for i, name in enumerate(names):
        out[:, i] = rows[name]
    return out


def _adjacent_block(rows: np.ndarray, names: tuple[str, ...] | list[str]) -> np.ndarray | None:
    """Contiguous [N, k] copy of k fields that sit next to each other with one native dtype, else None.

    Copying them as one opaque k*size-byte field is several times faster than numpy's strided
    per-element gather from packed records.
    """
    fields = rows.dtype.fields or {}
    if any(name not in fields for name in names):
        return None
    dtype, start = fields[names[0]][:2]
    if dtype.shape or not dtype.isnative:
        return None
    for i, name in enumerate(names):
        dt, off = fields[name][:2]
        if dt != dtype or off != start + i * dtype.itemsize:
            return None
    width = len(names) * dtype.itemsize
    opaque = np.dtype({"names": ["block"], "formats": [f"V{width}"], "offsets": [start], "itemsize": rows.itemsize})
    return rows.view(opaque)["block"].copy().view(dtype).reshape(rows.shape[0], len(names))


def _byte_triple(rows: np.ndarray, names: tuple[str, str, str]) -> np.ndarray | None:
    """[N, 3] uint8 copy of three adjacent uint8 fields, gathered as 4-byte items; None if they are not that.

    Why four: numpy copies power-of-two-sized items with a specialised loop, about three times
    faster than 3-byte items. The fourth byte (the next field, or the next row's first byte) is
    read and never used; the last row, which may have no byte after it, is copied on its own.
    """
    fields = rows.dtype.fields or {}
    if any(name not in fields for name in names) or not rows.flags.c_contiguous or rows.shape[0] == 0:
        return None
    start = fields[names[0]][1]
    if any(fields[name][0] != np.uint8 or fields[name][1] != start + i for i, name in enumerate(names)):
        return None
    n, stride = rows.shape[0], rows.itemsize
    raw = rows.reshape(-1).view(np.uint8)
    out = np.empty((n, 4), np.uint8)
    out.reshape(-1).view("V4")[: n - 1] = np.ndarray((n - 1,), "V4", buffer=raw, offset=start, strides=(stride,))
    last = (n - 1) * stride + start
    out[n - 1, :3] = raw[last : last + 3]
    return out[:, :3]


def _colors(rows: np.ndarray, names: tuple[str, str, str], notes: list[str]) -> np.ndarray:
    """[N, 3] colours: uint8 handed over as stored (``PointCloud`` converts them on first read), others float32 [0, 1]."""
    kind = rows.dtype[names[0]]
    triple = _byte_triple(rows, names)
    if triple is not None:
        return triple
    block = _adjacent_block(rows, names)
    if block is None:
        block = np.stack([rows[name] for name in names], axis=1)
    if block.dtype == np.uint8:
        return block
    if kind.kind != "f":
        top = 65535.0 if kind.itemsize >= 2 and kind.kind == "u" else 255.0
        out = np.multiply(block, np.float32(1.0 / top), dtype=np.float32)  # cast and scale in one pass
        if kind.kind == "i" or kind.itemsize > 2:
            np.clip(out, 0.0, 1.0, out=out)
        return out
    out = block.astype(np.float32)
    finite = out[np.isfinite(out)] if not np.isfinite(out.max()) else out
    if finite.size and finite.max() > 1.0:  # some tools write 0..255 as floats
        out *= np.float32(1.0 / 255.0)
        notes.append("float colours above 1 interpreted as 0..255")
    np.clip(out, 0.0, 1.0, out=out)
    return out


def point_cloud_from_vertex(rows: np.ndarray) -> PointCloud:
    _require(rows, ("x", "y", "z"), "vertex element")
    names = set(rows.dtype.names or ())
    report = ReadReport(format=FORMAT_PLY_POINT_CLOUD, count=int(rows.shape[0]), kept=int(rows.shape[0]))
    xyz = _columns(rows, ("x", "y", "z"))
    color_names = next((c for c in COLOR_NAME_SETS if names.issuperset(c)), None)
    if color_names is None:
        rgb = np.full((rows.shape[0], 3), 0.5, np.float32)
        report.notes.append("no colour properties; filled with neutral grey")
    else:
        rgb = _colors(rows, color_names, report.notes)
    normals = _columns(rows, NORMAL_NAMES) if names.issuperset(NORMAL_NAMES) else None
    return PointCloud(xyz=xyz, rgb=rgb, normals=normals, has_color=color_names is not None, report=report)


def gaussians_from_3dgs(rows: np.ndarray, n_sh_rest: int = 0) -> GaussianSplat:
    """INRIA layout: sigmoid(opacity), exp(scale_*), normalised rot_0..3 (w first), 0.5 + C0·f_dc."""
    _require(rows, ("x", "y", "z", *GAUSSIAN_PROPERTIES), "3DGS vertex element")
    n = int(rows.shape[0])
    quat, n_degenerate = normalize_quat(_columns(rows, ("rot_0", "rot_1", "rot_2", "rot_3")))
    with np.errstate(over="ignore"):
        scale = np.exp(_columns(rows, ("scale_0", "scale_1", "scale_2")))
    splat = GaussianSplat(
        xyz=_columns(rows, ("x", "y", "z")),
        rgb=dc_to_rgb(_columns(rows, ("f_dc_0", "f_dc_1", "f_dc_2"))),
        opacity=sigmoid(rows["opacity"]),
        scale=scale,
        quat=quat,
        report=ReadReport(format=FORMAT_PLY_3DGS, count=n, kept=n),
    )
    if n_sh_rest:
        splat.report.notes.append(f"{n_sh_rest} higher-order SH coefficients per splat ignored")
    if n_degenerate:
        splat.report.notes.append(f"{n_degenerate} zero-length rotations replaced by identity")
    return splat


def _unpack_unorm(value: np.ndarray, shift: int, bits: int) -> np.ndarray:
    mask = np.uint32((1 << bits) - 1)
    return ((value >> np.uint32(shift)) & mask).astype(np.float32) / np.float32((1 << bits) - 1)


def _unpack_111011(value: np.ndarray) -> np.ndarray:
    return np.stack([_unpack_unorm(value, 21, 11), _unpack_unorm(value, 11, 10), _unpack_unorm(value, 0, 11)], 1)


def _unpack_rotation(value: np.ndarray) -> np.ndarray:
    """2-10-10-10 "largest omitted" quaternion → components in stored order (rot_0..3 = w, x, y, z)."""
    norm = np.float32(np.sqrt(2.0))  # 1 / (sqrt(2) / 2)
    abc = [(_unpack_unorm(value, s, 10) - np.float32(0.5)) * norm for s in (20, 10, 0)]
    m = np.sqrt(np.maximum(0.0, 1.0 - (abc[0] ** 2 + abc[1] ** 2 + abc[2] ** 2))).astype(np.float32)
    largest = (value >> np.uint32(30)).astype(np.int64)
    q = np.empty((value.shape[0], 4), np.float32)
    orders = {0: (m, *abc), 1: (abc[0], m, abc[1], abc[2]), 2: (abc[0], abc[1], m, abc[2]), 3: (*abc, m)}
    for which, comps in orders.items():
        sel = largest == which
        if np.any(sel):
            q[sel] = np.stack([c[sel] for c in comps], axis=1)
    return q


def gaussians_from_supersplat(chunk: np.ndarray, vertex: np.ndarray) -> GaussianSplat:
    """SuperSplat / PlayCanvas compressed PLY: 256 splats per chunk, each chunk holding min/max
    bounds; positions and log-scales 11-10-11 bit, colour+opacity 8-8-8-8, rotation 2-10-10-10.
    The optional ``sh`` element (higher SH bands) is ignored."""
    _require(chunk, CHUNK_BOUNDS, "SuperSplat chunk element")
    _require(vertex, PACKED_PROPERTIES, "SuperSplat vertex element")
    n = int(vertex.shape[0])
    n_chunks = int(chunk.shape[0])
    if n_chunks * SUPERSPLAT_CHUNK_SIZE < n or (n and n_chunks > (n + SUPERSPLAT_CHUNK_SIZE - 1) // 256):
        raise scan_error(ScanErrorCode.SUPERSPLAT_INVALID,
                         f"{n_chunks} chunks do not match {n} splats ({SUPERSPLAT_CHUNK_SIZE} per chunk)",
                         chunks=n_chunks, count=n)
    ci = np.arange(n) // SUPERSPLAT_CHUNK_SIZE
    bounds = _columns(chunk, CHUNK_BOUNDS)[ci]
    packed = {name: vertex[name].astype(np.uint32) for name in PACKED_PROPERTIES}

    def lerp(lo: np.ndarray, hi: np.ndarray, t: np.ndarray) -> np.ndarray:
        return (lo * (1 - t) + hi * t).astype(np.float32)

    xyz = lerp(bounds[:, 0:3], bounds[:, 3:6], _unpack_111011(packed["packed_position"]))
    with np.errstate(over="ignore"):
        scale = np.exp(lerp(bounds[:, 6:9], bounds[:, 9:12], _unpack_111011(packed["packed_scale"])))
    col = packed["packed_color"]
    rgba = np.stack([_unpack_unorm(col, s, 8) for s in (24, 16, 8, 0)], axis=1)
    rgb = rgba[:, :3]
    notes = []
    if set(CHUNK_COLOR).issubset(chunk.dtype.names or ()):
        cb = _columns(chunk, CHUNK_COLOR)[ci]
        rgb = lerp(cb[:, 0:3], cb[:, 3:6], rgb)
    else:
        notes.append("chunk element has no colour bounds (older layout); colours used as stored")
    quat, n_degenerate = normalize_quat(_unpack_rotation(packed["packed_rotation"]))
    report = ReadReport(format=FORMAT_PLY_SUPERSPLAT, count=n, kept=n, notes=notes)
    if n_degenerate:
        report.notes.append(f"{n_degenerate} zero-length rotations replaced by identity")
    return GaussianSplat(xyz=xyz, rgb=np.clip(rgb, 0.0, 1.0).astype(np.float32),
                         opacity=np.ascontiguousarray(rgba[:, 3]), scale=scale.astype(np.float32),
                         quat=quat, report=report)
