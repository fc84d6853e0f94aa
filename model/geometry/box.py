"""The oriented box (yaw about +z only) and the few measures the geometric predicate rules need.

One box for every part of the model: duplicate merging and evaluation (exact IoU, ``iou.py``), the
generator's ground truth (``model/synth``) and grounding at inference, so all of them measure
overlap, contact and gaps the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from graphwrit3r.schemas.graph import SceneObject


@dataclass(frozen=True)
class Box:
    """An oriented box: centre (m), extents along its own axes (size[0] along ``yaw``), yaw (rad)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    @classmethod
    def from_object(cls, obj: SceneObject) -> Box:
        return cls(tuple(map(float, obj.center)), tuple(map(float, obj.size)), float(obj.yaw))

    @classmethod
    def tight(cls, points: np.ndarray, yaw: float, min_extent: float = 0.0) -> Box:
        """The smallest box at ``yaw`` holding every row of ``points`` [N, 3], no extent under ``min_extent``.

        The ``observed`` box convention (``schemas/box_convention.py``): what a scan saw of an object.
        """
        xyz = np.asarray(points, np.float64).reshape(-1, 3)
        if not len(xyz):
            raise ValueError("a tight box needs at least one point")
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.stack([c * xyz[:, 0] + s * xyz[:, 1], -s * xyz[:, 0] + c * xyz[:, 1], xyz[:, 2]], axis=1)
        lo, hi = local.min(axis=0), local.max(axis=0)
        mid, size = (lo + hi) / 2, np.maximum(hi - lo, min_extent)
        center = (c * mid[0] - s * mid[1], s * mid[0] + c * mid[1], mid[2])
        return cls(tuple(map(float, center)), tuple(map(float, size)), float(yaw))

    @property
    def bottom(self) -> float:
        return self.center[2] - self.size[2] / 2

    @property
    def top(self) -> float:
        return self.center[2] + self.size[2] / 2

    @property
    def volume(self) -> float:
        return self.size[0] * self.size[1] * self.size[2]

    def axes_xy(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors of the box's local x and y axes in the world xy plane."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([c, s]), np.array([-s, c])

    def to_local_xy(self, xy: np.ndarray) -> np.ndarray:
        """World xy points [N, 2] in the box's frame (origin at its centre)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = np.asarray(xy, np.float64).reshape(-1, 2) - np.asarray(self.center[:2])
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)

    def corners_xy(self) -> np.ndarray:
        """The footprint's four corners [4, 2], counter-clockwise."""
        ax, ay = self.axes_xy()
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c = np.asarray(self.center[:2])
        return np.stack([c - ax * hx - ay * hy, c + ax * hx - ay * hy, c + ax * hx + ay * hy, c - ax * hx + ay * hy])

    def contains_xy(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        local = self.to_local_xy(xy)
        return (np.abs(local[:, 0]) <= self.size[0] / 2 + margin) & (np.abs(local[:, 1]) <= self.size[1] / 2 + margin)

    def footprint(self) -> list[tuple[float, float]]:
        """The four xy corners, counter-clockwise, as Python floats (the exact IoU clips these)."""
        cx, cy, _ = self.center
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        return [(cx + c * u - s * v, cy + s * u + c * v) for u, v in local]

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the rows of ``points`` [N, 3] inside the box (used by tests and checks)."""
        d = points - np.asarray(self.center)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        u = c * d[:, 0] + s * d[:, 1]
        v = -s * d[:, 0] + c * d[:, 1]
        return (np.abs(u) <= self.size[0] / 2) & (np.abs(v) <= self.size[1] / 2) & (np.abs(d[:, 2]) <= self.size[2] / 2)


def footprint_gap(a: Box, b: Box) -> float:
    """Shortest horizontal distance between two footprints (0 when they overlap)."""
    ca, cb = a.corners_xy(), b.corners_xy()
    if _footprints_overlap(ca, cb):
        return 0.0
    return min(_points_to_polygon_edges(ca, cb), _points_to_polygon_edges(cb, ca))


def _footprints_overlap(ca: np.ndarray, cb: np.ndarray) -> bool:
    """Separating-axis test for two convex quadrilaterals."""
    for poly in (ca, cb):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        pa, pb = ca @ normals.T, cb @ normals.T
        if np.any((pa.max(axis=0) < pb.min(axis=0)) | (pb.max(axis=0) < pa.min(axis=0))):
            return False
    return True


def _points_to_polygon_edges(points: np.ndarray, poly: np.ndarray) -> float:
    starts, ends = poly, np.roll(poly, -1, axis=0)
    seg = ends - starts  # [E, 2]
    rel = points[:, None, :] - starts[None, :, :]  # [P, E, 2]
    t = np.clip((rel * seg).sum(-1) / np.maximum((seg * seg).sum(-1), 1e-12), 0.0, 1.0)
    closest = starts[None] + t[..., None] * seg[None]
    return float(np.sqrt(((points[:, None, :] - closest) ** 2).sum(-1)).min())


def box_overlap_depth(a: Box, b: Box) -> float:
    """How deep two boxes interpenetrate (m, >0) or how far apart they are (<= 0), approximately.

    Exact for boxes with equal yaw modulo pi/2 (everything in a synthetic room); used for the
    wall contact rules.
    """
    vertical = min(a.top, b.top) - max(a.bottom, b.bottom)
    gap = footprint_gap(a, b)
    if gap > 0:
        return -gap
    # overlapping footprints: penetration along b's local axes
    la = b.to_local_xy(a.corners_xy())
    pen_x = min(la[:, 0].max(), b.size[0] / 2) - max(la[:, 0].min(), -b.size[0] / 2)
    pen_y = min(la[:, 1].max(), b.size[1] / 2) - max(la[:, 1].min(), -b.size[1] / 2)
    return float(min(pen_x, pen_y, vertical))
