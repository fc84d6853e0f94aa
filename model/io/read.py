"""Entry points: detect a scan's format from its content and read it into the shared dataclasses.

Detection looks at bytes, not the file name: ``ply`` magic (then the header decides between
point cloud, 3DGS and SuperSplat), gzip or ``NGSP`` magic (SPZ), and otherwise a ``.splat``
plausibility test (size a multiple of 32 and sane leading records). The name's suffix is only a
tie-breaker for ``.splat``, which has no magic.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from graphwrit3r.model.io.clean import clean_scan
from graphwrit3r.model.io.decompress import GZIP_MAGIC, gunzip_bounded
from graphwrit3r.model.io.errors import ScanErrorCode, scan_error
from graphwrit3r.model.io.limits import DEFAULT_LIMITS, ReadLimits
from graphwrit3r.model.io.ply_body import binary_element_offsets, read_ascii_elements, read_binary_elements
from graphwrit3r.model.io.ply_header import PlyEncoding, PlyHeader, parse_ply_header
from graphwrit3r.model.io.ply_scan import (
    FORMAT_PLY_3DGS,
    FORMAT_PLY_POINT_CLOUD,
    FORMAT_PLY_SUPERSPLAT,
    classify_ply,
    count_sh_rest,
    gaussians_from_3dgs,
    gaussians_from_supersplat,
    needed_elements,
    point_cloud_from_vertex,
)
from graphwrit3r.model.io.ply_stream import (
    gaussians_layout,
    point_cloud_layout,
    stream_gaussians,
    stream_point_cloud,
)
from graphwrit3r.model.io.splat_format import SPLAT_RECORD, decode_splat_bytes
from graphwrit3r.model.io.spz import SPZ_MAGIC_BYTES, decode_spz_bytes
from graphwrit3r.model.io.types import GaussianSplat, Modality, PointCloud, ScanFormatError

FORMAT_SPLAT = "splat"
FORMAT_SPZ = "spz"
FORMAT_MODALITY: dict[str, Modality] = {
    FORMAT_PLY_POINT_CLOUD: Modality.POINT_CLOUD,
    FORMAT_PLY_3DGS: Modality.GAUSSIANS,
    FORMAT_PLY_SUPERSPLAT: Modality.GAUSSIANS,
    FORMAT_SPLAT: Modality.GAUSSIANS,
    FORMAT_SPZ: Modality.GAUSSIANS,
}
_FALLBACK_CODES: dict[str, ScanErrorCode] = {
    FORMAT_SPZ: ScanErrorCode.SPZ_INVALID,
    FORMAT_SPLAT: ScanErrorCode.SPLAT_INVALID,
    FORMAT_PLY_SUPERSPLAT: ScanErrorCode.SUPERSPLAT_INVALID,
    FORMAT_PLY_3DGS: ScanErrorCode.PLY_BODY_INVALID,
    FORMAT_PLY_POINT_CLOUD: ScanErrorCode.PLY_BODY_INVALID,
}
SPLAT_SNIFF_RECORDS = 1024
PLAUSIBLE_SPLAT_COORD = 1e5  # metres; a sniffed .splat record beyond this is not a .splat


def _file_size(path: Path, limits: ReadLimits) -> int:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise scan_error(ScanErrorCode.FILE_UNREADABLE, f"cannot open {path.name}: {exc.strerror}") from None
    if not path.is_file():
        raise scan_error(ScanErrorCode.FILE_UNREADABLE, f"{path.name} is not a regular file")
    if size > limits.max_file_bytes:
        raise scan_error(ScanErrorCode.FILE_TOO_LARGE,
                         f"file is {size} bytes, more than the limit of {limits.max_file_bytes}",
                         size=size, limit=limits.max_file_bytes)
    return size


def _read_head(path: Path, n: int) -> bytes:
    with open(path, "rb") as f:
        return f.read(n)


def _looks_like_splat(head: bytes, size: int, suffix: str) -> bool:
    if size == 0 or size % SPLAT_RECORD.itemsize:
        return False
    if suffix == ".splat":
        return True
    n = min(len(head), SPLAT_SNIFF_RECORDS * SPLAT_RECORD.itemsize) // SPLAT_RECORD.itemsize
    if n == 0:
        return False
    rec = np.frombuffer(head, SPLAT_RECORD, count=n)
    with np.errstate(invalid="ignore"):
        pos_ok = np.all(np.isfinite(rec["pos"])) and np.all(np.abs(rec["pos"]) < PLAUSIBLE_SPLAT_COORD)
        scale_ok = np.all(np.isfinite(rec["scale"])) and np.all((rec["scale"] > 0) & (rec["scale"] < 1e3))
    return bool(pos_ok and scale_ok)


def _ply_header(path: Path, size: int, limits: ReadLimits) -> PlyHeader:
    return parse_ply_header(_read_head(path, min(size, limits.max_header_bytes)), limits)


def _sniff(path: Path, limits: ReadLimits) -> tuple[str, int, PlyHeader | None]:
    """Format, size and (for PLY) the parsed header: the header is parsed here once and handed on."""
    size = _file_size(path, limits)
    head = _read_head(path, SPLAT_SNIFF_RECORDS * SPLAT_RECORD.itemsize)
    if head.startswith(b"ply"):
        header = _ply_header(path, size, limits)
        return classify_ply(header), size, header
    if head.startswith(SPZ_MAGIC_BYTES):
        return FORMAT_SPZ, size, None
    if head.startswith(GZIP_MAGIC):
        try:
            inner = gunzip_bounded(head, limits.max_decompressed_bytes, prefix_only=4,
                                   error=ScanErrorCode.UNKNOWN_FORMAT)
        except ScanFormatError:
            inner = b""
        if inner.startswith(SPZ_MAGIC_BYTES):
            return FORMAT_SPZ, size, None
        raise scan_error(ScanErrorCode.UNKNOWN_FORMAT, "gzip file that does not hold an SPZ payload")
    if _looks_like_splat(head, size, path.suffix.lower()):
        return FORMAT_SPLAT, size, None
    raise scan_error(ScanErrorCode.UNKNOWN_FORMAT,
                     "content matches no supported format (PLY, .splat, .spz)", size=size)


def detect_format(path: str | os.PathLike, *, limits: ReadLimits | None = None) -> str:
    """One of ``ply_point_cloud``, ``ply_3dgs``, ``ply_supersplat``, ``splat``, ``spz``; else
    ``ScanFormatError("unknown_format")`` (or the PLY header's own error for a broken PLY)."""
    return _sniff(Path(path), limits or DEFAULT_LIMITS)[0]


def _read_ply(path: Path, size: int, fmt: str, header: PlyHeader, limits: ReadLimits) -> PointCloud | GaussianSplat:
    wanted = needed_elements(fmt)
    missing = [name for name in wanted if header.element(name) is None]
    if missing:
        raise scan_error(ScanErrorCode.MISSING_PROPERTY, f"PLY has no {missing} element", missing=missing)
    if header.encoding == PlyEncoding.ASCII:
        if size > limits.max_ascii_bytes:
            raise scan_error(ScanErrorCode.FILE_TOO_LARGE,
                             f"ASCII PLY of {size} bytes exceeds the ASCII limit of {limits.max_ascii_bytes}",
                             size=size, limit=limits.max_ascii_bytes)
        elements = read_ascii_elements(path, header, wanted, size)
    else:
        streamed = _stream_ply(path, size, fmt, header)
        if streamed is not None:
            return streamed
        elements = read_binary_elements(path, header, wanted, size)
    if fmt == FORMAT_PLY_SUPERSPLAT:
        sh = header.element("sh")
        if sh is not None and sh.count != elements["vertex"].shape[0]:
            raise scan_error(ScanErrorCode.SUPERSPLAT_INVALID,
                             f"sh element has {sh.count} rows for {elements['vertex'].shape[0]} splats")
        return gaussians_from_supersplat(elements["chunk"], elements["vertex"])
    if fmt == FORMAT_PLY_3DGS:
        return gaussians_from_3dgs(elements["vertex"], count_sh_rest(header))
    return point_cloud_from_vertex(elements["vertex"])


def _stream_ply(path: Path, size: int, fmt: str, header: PlyHeader) -> PointCloud | GaussianSplat | None:
    """The scan read through ``ply_stream`` when its vertex layout is one that path handles, else None."""
    vertex = header.element("vertex")
    if fmt == FORMAT_PLY_POINT_CLOUD:
        layout = point_cloud_layout(vertex, header.encoding)
        if layout is not None:
            offset = binary_element_offsets(path, header, {"vertex"}, size)["vertex"]
            return stream_point_cloud(path, vertex, offset, layout)
    elif fmt == FORMAT_PLY_3DGS:
        layout = gaussians_layout(vertex, header.encoding)
        if layout is not None:
            offset = binary_element_offsets(path, header, {"vertex"}, size)["vertex"]
            return stream_gaussians(path, vertex, offset, layout, count_sh_rest(header))
    return None


def _read_compressed_splats(path: Path, size: int, fmt: str, limits: ReadLimits) -> GaussianSplat:
    data = _read_head(path, size)
    return decode_spz_bytes(data, limits) if fmt == FORMAT_SPZ else decode_splat_bytes(data, limits)


def read_scan(path: str | os.PathLike, *, limits: ReadLimits | None = None) -> PointCloud | GaussianSplat:
    """Read any supported scan, cleaned (non-finite rows dropped, downsampled beyond
    ``limits.max_points``) with ``report`` filled. Raises only ``ScanFormatError``."""
    return _read(Path(path), limits or DEFAULT_LIMITS, None)


def _read(path: Path, limits: ReadLimits, modality: Modality | None) -> PointCloud | GaussianSplat:
    fmt = "unknown"
    try:
        fmt, size, header = _sniff(path, limits)
        if modality is not None and FORMAT_MODALITY[fmt] != modality:
            raise scan_error(ScanErrorCode.WRONG_MODALITY,
                             f"expected {modality.value} but the file is {fmt} ({FORMAT_MODALITY[fmt].value})",
                             format=fmt, expected=modality.value)
        if header is not None:
            scan = _read_ply(path, size, fmt, header, limits)
        else:
            scan = _read_compressed_splats(path, size, fmt, limits)
    except ScanFormatError:
        raise
    except MemoryError:
        raise scan_error(ScanErrorCode.FILE_TOO_LARGE, "not enough memory to read this scan") from None
    except (OSError, ValueError, ArithmeticError, LookupError, struct.error) as exc:
        # last line of defence: a reader bug must still surface as a typed error, not a crash
        code = _FALLBACK_CODES.get(fmt, ScanErrorCode.UNKNOWN_FORMAT)
        raise scan_error(code, f"could not decode {fmt}: {type(exc).__name__}: {exc}") from None
    scan.report.format = fmt
    return clean_scan(scan, limits.max_points)


def read_point_cloud(path: str | os.PathLike, *, limits: ReadLimits | None = None) -> PointCloud:
    """Like :func:`read_scan` but raises ``wrong_modality`` for splat files."""
    return _read(Path(path), limits or DEFAULT_LIMITS, Modality.POINT_CLOUD)  # type: ignore[return-value]


def read_gaussians(path: str | os.PathLike, *, limits: ReadLimits | None = None) -> GaussianSplat:
    """Like :func:`read_scan` but raises ``wrong_modality`` for point-cloud PLYs."""
    return _read(Path(path), limits or DEFAULT_LIMITS, Modality.GAUSSIANS)  # type: ignore[return-value]
