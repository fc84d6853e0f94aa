"""Exact 3D IoU of yaw-oriented boxes (rotation about +z only).

Why exact: box IoU at 0.25 / 0.5 decides detection true positives, and an axis-aligned
approximation of rotated furniture is badly wrong at 45 degrees. The xy footprints are
convex rectangles, so their intersection is found by Sutherland-Hodgman clipping; the z
overlap is a 1-D interval. A cheap axis-aligned hull test first skips the pairs that
cannot touch, which keeps an all-pairs matrix for a 25-object scene well under a millisecond
or two.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from graphwrit3r.model.geometry.box import Box

_EPS = 1e-12


def polygon_area(poly: Sequence[tuple[float, float]]) -> float:
    """Shoelace area (positive for counter-clockwise polygons)."""
    n = len(poly)
    if n < 3:
        return 0.0
    total = 0.0
    for i in range(n):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % n]
        total += x0 * y1 - x1 * y0
    return total / 2.0


def clip_convex(subject: list[tuple[float, float]], clip: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sutherland-Hodgman: the part of convex polygon ``subject`` inside convex CCW polygon ``clip``."""
    output = subject
    n = len(clip)
    for i in range(n):
        if not output:
            break
        ax, ay = clip[i]
        bx, by = clip[(i + 1) % n]
        ex, ey = bx - ax, by - ay

        def side(p: tuple[float, float], ax=ax, ay=ay, ex=ex, ey=ey) -> float:
            return ex * (p[1] - ay) - ey * (p[0] - ax)

        inputs, output = output, []
        prev = inputs[-1]
        prev_side = side(prev)
        for cur in inputs:
            cur_side = side(cur)
            if cur_side >= 0:
                if prev_side < 0:
                    output.append(_intersect(prev, cur, prev_side, cur_side))
                output.append(cur)
            elif prev_side >= 0:
                output.append(_intersect(prev, cur, prev_side, cur_side))
            prev, prev_side = cur, cur_side
    return output


def _intersect(p, q, sp: float, sq: float) -> tuple[float, float]:
    t = sp / (sp - sq)
    return (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))


def _z_overlap(a: Box, b: Box) -> float:
    return min(a.center[2] + a.size[2] / 2, b.center[2] + b.size[2] / 2) - max(
        a.center[2] - a.size[2] / 2, b.center[2] - b.size[2] / 2
    )


def intersection_volume(a: Box, b: Box, footprints: tuple[list, list] | None = None) -> float:
    """Exact volume of the intersection of two yaw-oriented boxes (``footprints`` may be precomputed)."""
    z_overlap = _z_overlap(a, b)
    if z_overlap <= 0:
        return 0.0
    fa, fb = footprints or (a.footprint(), b.footprint())
    area = polygon_area(clip_convex(fa, fb))
    return max(area, 0.0) * z_overlap


def box_iou(a: Box, b: Box, footprints: tuple[list, list] | None = None) -> float:
    """3D intersection over union of two yaw-oriented boxes, in [0, 1]."""
    inter = intersection_volume(a, b, footprints)
    union = a.volume + b.volume - inter
    return float(inter / union) if union > _EPS else 0.0


def iou_matrix(rows: Sequence[Box], cols: Sequence[Box]) -> np.ndarray:
    """IoU for every (row, col) pair; pairs whose rotated-box hulls (xy AABB) or z ranges miss are 0 unclipped."""
    out = np.zeros((len(rows), len(cols)), dtype=np.float64)
    if not rows or not cols:
        return out
    row_fp = [b.footprint() for b in rows]
    col_fp = [b.footprint() for b in cols]
    r_lo, r_hi = _hulls(rows, row_fp)
    c_lo, c_hi = _hulls(cols, col_fp)
    may_touch = np.all((r_lo[:, None, :] < c_hi[None, :, :]) & (c_lo[None, :, :] < r_hi[:, None, :]), axis=-1)
    for i, j in zip(*np.nonzero(may_touch), strict=True):
        out[i, j] = box_iou(rows[i], cols[j], (row_fp[i], col_fp[j]))
    return out


def _hulls(boxes: Sequence[Box], footprints: list[list[tuple[float, float]]]) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned [lo, hi] (x, y, z) of each rotated box, from its xy corners and z extent."""
    xy = np.asarray(footprints, dtype=np.float64)  # [n, 4, 2]
    z = np.array([(b.center[2] - b.size[2] / 2, b.center[2] + b.size[2] / 2) for b in boxes])
    lo = np.concatenate([xy.min(axis=1), z[:, :1]], axis=1)
    hi = np.concatenate([xy.max(axis=1), z[:, 1:]], axis=1)
    return lo, hi


def center_distances(rows: Sequence[Box], cols: Sequence[Box]) -> np.ndarray:
    """Euclidean distance between box centres, [len(rows), len(cols)]."""
    if not rows or not cols:
        return np.zeros((len(rows), len(cols)), dtype=np.float64)
    rc, _ = _centres_and_sizes(rows)
    cc, _ = _centres_and_sizes(cols)
    return np.linalg.norm(rc[:, None, :] - cc[None, :, :], axis=-1)


def _centres_and_sizes(boxes: Sequence[Box]) -> tuple[np.ndarray, np.ndarray]:
    return (
        np.array([b.center for b in boxes], dtype=np.float64),
        np.array([b.size for b in boxes], dtype=np.float64),
    )
