"""Binary PLY vertex rows streamed through a cache-sized buffer straight into the carrier arrays.

Why: copying fields out of packed rows costs several times a plain read when numpy gathers
them from a memory map (each strided, unaligned copy runs its slowest loop and the file bytes
cross memory twice). Here a chunk of rows is read with ``readinto`` into one reused buffer
that fits in cache, every field block is gathered from it into the preallocated outputs, and
the 3DGS activations run on that chunk while it is still in cache.

Only the common layouts take this path (little-endian float32 positions, 8-bit colours, all
float32 splat fields); any other file is read by ``ply_body`` + ``ply_scan`` as before, and
both paths give the same arrays.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator

import numpy as np

from graphwrit3r.model.io.errors import ScanErrorCode, scan_error
from graphwrit3r.model.io.ply_header import PlyElement, PlyEncoding
from graphwrit3r.model.io.ply_scan import (
    COLOR_NAME_SETS,
    FORMAT_PLY_3DGS,
    FORMAT_PLY_POINT_CLOUD,
    NORMAL_NAMES,
)
from graphwrit3r.model.io.splat_math import dc_to_rgb_inplace, normalize_quat_inplace, sigmoid_inplace
from graphwrit3r.model.io.types import GaussianSplat, PointCloud, ReadReport

CHUNK_BYTES = 1 << 18  # file bytes per chunk: buffer plus its gathered rows stay in a 1 MiB L2
MAX_GATHER_ITEM = 16  # widest item numpy copies with a size-specialised loop
QUAT_NAMES = ("rot_0", "rot_1", "rot_2", "rot_3")
SCALE_NAMES = ("scale_0", "scale_1", "scale_2")
DC_NAMES = ("f_dc_0", "f_dc_1", "f_dc_2")


def _block(dtype: np.dtype, names: tuple[str, ...], kind: str) -> int | None:
    """Byte offset of ``names`` when they sit next to each other as native little-endian ``kind``, else None."""
    fields = dtype.fields or {}
    if any(name not in fields for name in names):
        return None
    item = np.dtype("<" + kind)
    start = fields[names[0]][1]
    for i, name in enumerate(names):
        dt, off = fields[name][:2]
        if dt != item or off != start + i * item.itemsize:
            return None
    return start


def _little_endian_host(encoding: PlyEncoding) -> bool:
    return encoding == PlyEncoding.BINARY_LE and np.little_endian


def point_cloud_layout(element: PlyElement, encoding: PlyEncoding) -> dict[str, int] | None:
    """Offsets of the xyz / colour / normal blocks when this vertex layout can be streamed, else None."""
    if not _little_endian_host(encoding) or element.has_lists:
        return None
    dtype = element.dtype(encoding)
    names = set(dtype.names or ())
    layout = {"xyz": _block(dtype, ("x", "y", "z"), "f4")}
    colours = next((c for c in COLOR_NAME_SETS if names.issuperset(c)), None)
    if colours is not None:
        layout["rgb"] = _block(dtype, colours, "u1")
    if names.issuperset(NORMAL_NAMES):
        layout["normals"] = _block(dtype, NORMAL_NAMES, "f4")
    if any(offset is None for offset in layout.values()):
        return None
    return layout  # type: ignore[return-value]


def gaussians_layout(element: PlyElement, encoding: PlyEncoding) -> dict[str, int] | None:
    """Offsets of the blocks an INRIA 3DGS vertex needs when they are all float32 and streamable, else None."""
    if not _little_endian_host(encoding) or element.has_lists:
        return None
    dtype = element.dtype(encoding)
    layout = {"xyz": _block(dtype, ("x", "y", "z"), "f4"), "dc": _block(dtype, DC_NAMES, "f4"),
              "opacity": _block(dtype, ("opacity",), "f4"), "scale": _block(dtype, SCALE_NAMES, "f4"),
              "quat": _block(dtype, QUAT_NAMES, "f4")}
    if any(offset is None for offset in layout.values()):
        return None
    return layout  # type: ignore[return-value]


def _truncated_while_reading(element: str, needed: int, got: int):
    return scan_error(
        ScanErrorCode.PLY_TRUNCATED,
        f"element {element!r} needs {needed} bytes but the file ended after {got}",
        element=element, bytes_needed=needed, bytes_available=got,
    )


def chunk_buffer(element: PlyElement, chunk_rows: int) -> np.ndarray:
    """The reused read buffer: ``chunk_rows`` rows plus ``MAX_GATHER_ITEM`` spare bytes, so a gather
    may read a whole power-of-two item at the last row."""
    return np.zeros(min(chunk_rows, max(element.count, 1)) * element.row_bytes() + MAX_GATHER_ITEM, np.uint8)


def row_chunks(path: str | os.PathLike, element: PlyElement, offset: int, chunk_rows: int,
               buf: np.ndarray) -> Iterator[tuple[int, int]]:
    """(first row, row count) per chunk of ``element``'s rows, each read into ``buf`` (see ``chunk_buffer``).

    A file that ends early (it shrank after its size was checked) raises ``ply_truncated``.
    """
    row = element.row_bytes()
    view = memoryview(buf)
    with open(path, "rb", buffering=0) as f:
        f.seek(offset)
        for start in range(0, element.count, chunk_rows):
            rows = min(chunk_rows, element.count - start)
            want, got = rows * row, 0
            while got < want:
                n = f.readinto(view[got:want])
                if not n:
                    raise _truncated_while_reading(element.name, element.count * row, start * row + got)
                got += n
            yield start, rows


@functools.cache
def overlapping_writes_in_order() -> bool:
    """Whether this numpy copies items into a self-overlapping destination one after another in
    row order, which the 16-byte-at-a-12-byte-stride write relies on; numpy does not document it,
    so it is checked once on a small probe and the exact-width copy is used where it fails."""
    rows, width, item = 64, 12, 16
    rng = np.random.default_rng(0)
    source = rng.integers(0, 256, (rows, item), dtype=np.uint8)
    expected = source[:, :width].copy()
    flat = np.zeros(rows * width, np.uint8)
    void = np.dtype(f"V{item}")
    out = np.ndarray((rows - 1,), void, buffer=flat, strides=(width,))
    out[:] = source[: rows - 1].reshape(-1).view(void)
    flat[(rows - 1) * width :] = expected[-1]
    return bool(np.array_equal(flat.reshape(rows, width), expected))


def _power_of_two_at_least(width: int) -> int:
    return 1 << (width - 1).bit_length()


class _Gatherer:
    """Copies a ``width``-byte field block out of each buffered row into the contiguous ``out`` rows.

    Why this shape: numpy copies strided items to or from contiguous memory with loops
    specialised for 1/2/4/8/16-byte items, but falls back to a per-item ``memmove`` for other
    sizes or when both sides are strided and unaligned (about five times slower). So a 12-byte
    block is gathered as 16-byte items into a contiguous scratch array, then written to ``out``
    as 16-byte items at a 12-byte stride, in row order: each item's 4 extra bytes land on the
    next row's start and are overwritten by it. Only the very last row is copied at its width.
    When ``out`` rows are a power of two bytes wide, items go straight from the buffer to ``out``.
    """

    def __init__(self, out: np.ndarray, buf: np.ndarray, offset: int, stride: int, chunk_rows: int) -> None:
        n = out.shape[0]
        self.width = out.strides[0]  # bytes per output row (``out`` is C-contiguous)
        self._flat = out.reshape(-1).view(np.uint8)
        item = _power_of_two_at_least(self.width)
        self._item = item if item <= MAX_GATHER_ITEM and (item == self.width or overlapping_writes_in_order()) else self.width
        void = np.dtype(f"V{self._item}")
        self._source = np.ndarray((chunk_rows,), void, buffer=buf, offset=offset, strides=(stride,))
        if self._item == self.width:
            self._scratch = None
            self._out = self._flat.view(void)
        else:
            self._scratch = np.empty(chunk_rows, void)
            # row i's item may run 4 bytes past row i, so the last row has no item of its own
            self._out = np.ndarray((max(n - 1, 0),), void, buffer=self._flat, strides=(self.width,))
        self._n = n

    def __call__(self, first: int, rows: int) -> None:
        """Rows ``first .. first + rows`` of ``out`` from the rows now in the buffer."""
        if self._scratch is None:
            self._out[first : first + rows] = self._source[:rows]
            return
        scratch = self._scratch[:rows]
        scratch[:] = self._source[:rows]
        whole = min(rows, self._n - 1 - first)
        self._out[first : first + whole] = scratch[:whole]
        if whole < rows:  # the last row of the array
            last = (self._n - 1) * self.width
            self._flat[last : last + self.width] = scratch[rows - 1 : rows].view(np.uint8)[: self.width]


def _chunk_rows(element: PlyElement, chunk_rows: int | None) -> int:
    """Rows per chunk: ``CHUNK_BYTES`` worth unless given, never more than the element holds."""
    rows = chunk_rows if chunk_rows is not None else CHUNK_BYTES // max(1, element.row_bytes())
    return max(1, min(rows, element.count))


def stream_point_cloud(path: str | os.PathLike, element: PlyElement, offset: int, layout: dict[str, int],
                       chunk_rows: int | None = None) -> PointCloud:
    """A ``PointCloud`` from a streamable vertex element (see ``point_cloud_layout``), as ``ply_scan`` builds it.

    8-bit colours land in an [N, 4] array whose first three columns are handed over (one
    power-of-two copy per row, as ``ply_scan`` does); they convert to float on first read.
    """
    n, stride, k = element.count, element.row_bytes(), _chunk_rows(element, chunk_rows)
    buf = chunk_buffer(element, k)
    outputs = {"xyz": np.empty((n, 3), np.float32)}
    if "rgb" in layout:
        outputs["rgb"] = np.empty((n, 4), np.uint8)
    if "normals" in layout:
        outputs["normals"] = np.empty((n, 3), np.float32)
    gathers = [_Gatherer(out, buf, layout[name], stride, k) for name, out in outputs.items()]
    for first, rows in row_chunks(path, element, offset, k, buf):
        for gather in gathers:
            gather(first, rows)
    report = ReadReport(format=FORMAT_PLY_POINT_CLOUD, count=n, kept=n)
    if "rgb" in outputs:
        rgb = outputs["rgb"][:, :3]
    else:
        rgb = np.full((n, 3), 0.5, np.float32)
        report.notes.append("no colour properties; filled with neutral grey")
    return PointCloud(xyz=outputs["xyz"], rgb=rgb, normals=outputs.get("normals"), has_color="rgb" in outputs,
                      report=report)


def _activate(rgb: np.ndarray, opacity: np.ndarray, scale: np.ndarray, quat: np.ndarray) -> int:
    """The 3DGS activations in place on one chunk (while it is in cache); returns the zero-length rotations.

    The caller holds ``np.errstate`` open over the whole loop (entering it per chunk costs more
    than the arithmetic of a small chunk). ``splat_math``'s in-place forms are the arithmetic of
    its whole-array ones, so the values equal those of the other readers.
    """
    dc_to_rgb_inplace(rgb)
    sigmoid_inplace(opacity)
    np.exp(scale, out=scale)
    return normalize_quat_inplace(quat)


def stream_gaussians(path: str | os.PathLike, element: PlyElement, offset: int, layout: dict[str, int],
                     n_sh_rest: int = 0, chunk_rows: int | None = None) -> GaussianSplat:
    """A ``GaussianSplat`` from a streamable INRIA 3DGS vertex element, as ``ply_scan.gaussians_from_3dgs`` builds it."""
    n, stride, k = element.count, element.row_bytes(), _chunk_rows(element, chunk_rows)
    widths = {"xyz": 3, "dc": 3, "opacity": 1, "scale": 3, "quat": 4}
    outputs = {name: np.empty((n, w) if w > 1 else (n,), np.float32) for name, w in widths.items()}
    buf = chunk_buffer(element, k)
    gathers = [_Gatherer(out, buf, layout[name], stride, k) for name, out in outputs.items()]
    n_degenerate = 0
    # one floating-point state for the whole loop: overflowing exp and zero-length rotations are expected
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for first, rows in row_chunks(path, element, offset, k, buf):
            for gather in gathers:
                gather(first, rows)
            part = slice(first, first + rows)
            n_degenerate += _activate(*(outputs[name][part] for name in ("dc", "opacity", "scale", "quat")))
    report = ReadReport(format=FORMAT_PLY_3DGS, count=n, kept=n)
    if n_sh_rest:
        report.notes.append(f"{n_sh_rest} higher-order SH coefficients per splat ignored")
    if n_degenerate:
        report.notes.append(f"{n_degenerate} zero-length rotations replaced by identity")
    return GaussianSplat(xyz=outputs["xyz"], rgb=outputs["dc"], opacity=outputs["opacity"],
                         scale=outputs["scale"], quat=outputs["quat"], report=report)
