"""Turn what a caller has (a path, bytes, an open file, or in-memory arrays) into multipart parts.

Paths and open files are streamed by httpx, never read whole; arrays are written once to a
temporary binary PLY with the project's own writer, so the server reads them like any upload.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import ExitStack
from pathlib import Path
from typing import IO, Any, Protocol, runtime_checkable

from .errors import INVALID_INPUT, GraphWriterError


@runtime_checkable
class ArrayScan(Protocol):
    """The readers' ``PointCloud`` / ``GaussianSplat``, matched by shape so the clients never import the model."""

    modality: str

    def write_ply(self, path: str | os.PathLike[str]) -> None: ...


# What may be passed as a scan: a path, raw bytes, an open binary file, ``(filename, bytes|file)``,
# or the readers' own array containers.
ScanSource = str | os.PathLike[str] | bytes | IO[bytes] | tuple[str, bytes | IO[bytes]] | ArrayScan

POINT_CLOUD_FIELD = "point_cloud"
GAUSSIANS_FIELD = "gaussians"
OPTIONS_FIELD = "options"
OCTET = "application/octet-stream"

FilePart = tuple[str, tuple[str, Any, str]]


def _is_array_scan(scan: object) -> bool:
    """True for the readers' containers (their ``modality`` is one of the two upload fields)."""
    return isinstance(scan, ArrayScan) and scan.modality in (POINT_CLOUD_FIELD, GAUSSIANS_FIELD)


def _array_part(stack: ExitStack, field: str, scan: ArrayScan) -> FilePart:
    if field == POINT_CLOUD_FIELD and scan.modality != POINT_CLOUD_FIELD:
        raise GraphWriterError(INVALID_INPUT, "point_cloud must be a PointCloud, not a GaussianSplat")
    if field == GAUSSIANS_FIELD and scan.modality != GAUSSIANS_FIELD:
        raise GraphWriterError(INVALID_INPUT, "gaussians must be a GaussianSplat, not a PointCloud")
    tmp_dir = stack.enter_context(tempfile.TemporaryDirectory(prefix="graphwrit3r-upload-"))
    path = Path(tmp_dir) / f"{field}.ply"
    scan.write_ply(path)
    return field, (path.name, stack.enter_context(open(path, "rb")), OCTET)


def _part(stack: ExitStack, field: str, scan: ScanSource) -> FilePart:
    if _is_array_scan(scan):
        return _array_part(stack, field, scan)
    if isinstance(scan, tuple):
        name, content = scan
        return field, (os.path.basename(name) or f"{field}.ply", content, OCTET)
    if isinstance(scan, bytes | bytearray | memoryview):
        return field, (f"{field}.ply", bytes(scan), OCTET)
    if isinstance(scan, str | os.PathLike):
        path = Path(scan)
        if not path.is_file():
            raise GraphWriterError(INVALID_INPUT, f"{field}: no such file: {path}", {"path": str(path)})
        return field, (path.name, stack.enter_context(open(path, "rb")), OCTET)
    if hasattr(scan, "read"):
        name = os.path.basename(str(getattr(scan, "name", ""))) or f"{field}.ply"
        return field, (name, scan, OCTET)
    raise GraphWriterError(INVALID_INPUT, f"{field}: cannot upload a {type(scan).__name__}")


GAUSSIAN_SUFFIXES = (".splat", ".spz", ".ksplat")
SPLAT_PLY_MARKERS = (b"property float f_dc_0", b"property float opacity", b"packed_position")
HEADER_SNIFF_BYTES = 64 * 1024


def guess_field(path: str | os.PathLike[str]) -> str:
    """Which upload field a scan file belongs in, from its name and PLY header (no full read).

    The server reads every format under either field name it fits; this only picks the right one
    when a caller gives a single file without saying what it is (``graphwrit3r infer --server``).
    """
    path = Path(path)
    name = path.name.lower()
    if name.endswith(GAUSSIAN_SUFFIXES):
        return GAUSSIANS_FIELD
    try:
        with open(path, "rb") as handle:
            head = handle.read(HEADER_SNIFF_BYTES)
    except OSError:
        return POINT_CLOUD_FIELD  # the upload itself reports the missing file
    if head.startswith(b"ply"):
        header = head.split(b"end_header", 1)[0]
        if any(marker in header for marker in SPLAT_PLY_MARKERS):
            return GAUSSIANS_FIELD
    return POINT_CLOUD_FIELD


def scan_parts(
    stack: ExitStack, point_cloud: ScanSource | None, gaussians: ScanSource | None
) -> list[FilePart]:
    """Multipart file parts for the given scans; files opened here close with ``stack``."""
    if point_cloud is None and gaussians is None:
        raise GraphWriterError(INVALID_INPUT, "give a point_cloud, gaussians, or both")
    parts = []
    if point_cloud is not None:
        parts.append(_part(stack, POINT_CLOUD_FIELD, point_cloud))
    if gaussians is not None:
        parts.append(_part(stack, GAUSSIANS_FIELD, gaussians))
    return parts
