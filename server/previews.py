"""A decimated copy of each upload's points, kept with its graph, so a shared graph link shows the scan.

Format (``application/x-graphwrit3r-preview``, little-endian): the 4 bytes ``GW3P``, a uint32
point count ``n``, then ``n`` x 3 float32 positions (metres, the upload's frame) and ``n`` x 3
uint8 colours. ``MAX_PREVIEW_POINTS`` points make at most 375 kB. The server decodes every
upload format it accepts (PLY, 3DGS, compressed PLY, .splat, .spz), so the viewer previews all
of them without decoding them itself. Retention: a preview lives exactly as long as its graph
(written when the job succeeds, removed by ``DELETE /v1/scene-graphs/{id}``).
"""

from __future__ import annotations

import logging
import os
import struct
from pathlib import Path

import numpy as np

from graphwrit3r.model.io.types import GaussianSplat, PointCloud

MAGIC = b"GW3P"
MEDIA_TYPE = "application/x-graphwrit3r-preview"
MAX_PREVIEW_POINTS = 25_000
_GRAPH_ID_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_")

log = logging.getLogger(__name__)


def encode_preview(scan: PointCloud | GaussianSplat, max_points: int = MAX_PREVIEW_POINTS) -> bytes:
    """Up to ``max_points`` of the scan's points (an even random subset, the same on every call)."""
    n = len(scan.xyz)
    keep = np.arange(n) if n <= max_points else np.sort(np.random.default_rng(0).choice(n, max_points, replace=False))
    xyz = np.ascontiguousarray(scan.xyz[keep], dtype="<f4")
    rgb = np.clip(np.round(np.asarray(scan.rgb[keep], dtype=np.float32) * 255), 0, 255).astype(np.uint8)
    return MAGIC + struct.pack("<I", len(keep)) + xyz.tobytes() + rgb.tobytes()


def decode_preview(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(xyz [n, 3] float32, rgb [n, 3] uint8) of an encoded preview (raises ValueError when malformed)."""
    if data[:4] != MAGIC or len(data) < 8:
        raise ValueError("not a GraphWrit3R preview")
    (n,) = struct.unpack_from("<I", data, 4)
    if len(data) != 8 + 15 * n:
        raise ValueError("preview length does not match its point count")
    xyz = np.frombuffer(data, dtype="<f4", count=3 * n, offset=8).reshape(n, 3)
    rgb = np.frombuffer(data, dtype=np.uint8, count=3 * n, offset=8 + 12 * n).reshape(n, 3)
    return xyz, rgb


class PreviewStore:
    """One file per graph under ``directory``; writes are atomic, failures only logged (a preview is optional)."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)

    def _path(self, graph_id: str) -> Path | None:
        if not graph_id or not set(graph_id) <= _GRAPH_ID_CHARS:
            return None
        return self.directory / f"{graph_id}.gw3p"

    def save(self, graph_id: str, point_cloud: PointCloud | None, gaussians: GaussianSplat | None) -> None:
        scan = point_cloud if point_cloud is not None else gaussians
        path = self._path(graph_id)
        if scan is None or path is None or len(scan.xyz) == 0:
            return
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".part")
            tmp.write_bytes(encode_preview(scan))
            os.replace(tmp, path)
        except OSError as exc:
            log.warning("could not store the preview of graph %s: %s", graph_id, exc)

    def load(self, graph_id: str) -> bytes | None:
        path = self._path(graph_id)
        try:
            return path.read_bytes() if path is not None else None
        except OSError:
            return None

    def delete(self, graph_id: str) -> None:
        path = self._path(graph_id)
        if path is not None:
            path.unlink(missing_ok=True)
