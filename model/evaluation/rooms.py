"""Room-layer scores: polygon IoU, and how well a predicted partition matches the true rooms.

Why rasterised IoU: room outlines are small polygons (tens of vertices, possibly concave), and
a 2 cm raster is exact enough for a score while needing no geometry library.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

RASTER_M = 0.02


def inside_polygon(xy: np.ndarray, polygon: Sequence[Sequence[float]]) -> np.ndarray:
    """Even-odd rule: True for the points of ``xy`` [N, 2] inside ``polygon``."""
    poly = np.asarray(polygon, np.float64)
    x, y = xy[:, 0][:, None], xy[:, 1][:, None]
    ax, ay = poly[:, 0][None], poly[:, 1][None]
    bx, by = np.roll(poly[:, 0], -1)[None], np.roll(poly[:, 1], -1)[None]
    crosses = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        at = ax + (y - ay) * (bx - ax) / (by - ay)
    return (np.count_nonzero(crosses & (x < at), axis=1) % 2) == 1


def polygon_area(polygon: Sequence[Sequence[float]]) -> float:
    """Shoelace area of a simple polygon (m^2)."""
    p = np.asarray(polygon, np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def polygon_iou(a: Sequence[Sequence[float]], b: Sequence[Sequence[float]], raster_m: float = RASTER_M) -> float:
    """Intersection over union of two plan polygons (metres): the intersection rasterised over the
    overlap of their bounds, the union from the exact areas."""
    pa, pb = np.asarray(a, np.float64), np.asarray(b, np.float64)
    lo = np.maximum(pa.min(axis=0), pb.min(axis=0))
    hi = np.minimum(pa.max(axis=0), pb.max(axis=0))
    xs = np.arange(lo[0] + raster_m / 2, hi[0], raster_m)
    ys = np.arange(lo[1] + raster_m / 2, hi[1], raster_m)
    if not len(xs) or not len(ys):
        return 0.0
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    inter = np.count_nonzero(inside_polygon(grid, pa) & inside_polygon(grid, pb)) * raster_m * raster_m
    union = polygon_area(pa) + polygon_area(pb) - inter
    return float(min(inter / union, 1.0)) if union > 0 else 0.0


@dataclass(frozen=True)
class RoomScores:
    true_rooms: int
    predicted_rooms: int
    matched: int  # true rooms matched one-to-one to a predicted room with IoU >= min_iou
    mean_iou: float  # over the true rooms (0 for an unmatched one)
    ious: tuple[float, ...]

    @property
    def count_correct(self) -> bool:
        return self.true_rooms == self.predicted_rooms

    @property
    def recall(self) -> float:
        return self.matched / self.true_rooms if self.true_rooms else 1.0


def score_rooms(true: Sequence[Sequence[Sequence[float]]], predicted: Sequence[Sequence[Sequence[float]]],
                min_iou: float = 0.5) -> RoomScores:
    """One-to-one matching of true and predicted outlines by IoU (Hungarian)."""
    if not true or not predicted:
        return RoomScores(len(true), len(predicted), 0, 0.0, tuple(0.0 for _ in true))
    iou = np.array([[polygon_iou(t, p) for p in predicted] for t in true])
    rows, cols = linear_sum_assignment(-iou)
    per_true = np.zeros(len(true))
    per_true[rows] = iou[rows, cols]
    matched = int(np.count_nonzero(per_true >= min_iou))
    return RoomScores(len(true), len(predicted), matched, float(per_true.mean()), tuple(float(v) for v in per_true))


__all__ = ["RoomScores", "inside_polygon", "polygon_area", "polygon_iou", "score_rooms"]
