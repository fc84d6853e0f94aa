"""Robust framing: where a scan's grid starts, measured from its surfaces rather than its extremes.

The position bins and the encoder's coordinates count from the grid origin. Taking the minimum
corner of all points lets one stray point, a few points under the floor or a far outlier cluster
move every box the model writes. Here the origin comes from the scan's bulk instead:

1. isolated points are left out (fewer than ``MIN_NEIGHBOURS`` points in the surrounding
   3 x 3 x 3 block of ``NEIGHBOUR_CELL_M`` cells): strays and lone floaters; so are clusters
   cut off from the scan's largest connected part (``COMPONENT_CELL_M`` cells touching), such as
   an outlier blob or what was seen through a window;
2. x and y start at a low percentile of what is left (a wall's inner face on a clean scan);
3. z starts just under the floor: the lowest dense horizontal layer (a peak of the height
   histogram), so points under the floor do not lower it and the floor may sit at any height.

On a clean generated room this lands within a centimetre of the old minimum corner, so a
checkpoint trained on that convention reads clean scans as before. Points below the origin (under
the floor, outside the percentile) cannot sit on the grid and are dropped with the isolated ones;
:class:`Framing` says which.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

NEIGHBOUR_CELL_M = 0.1
MIN_NEIGHBOURS = 4  # the point itself and at least three others within about 15 cm
PLAN_QUANTILE = 0.0005
PLAN_MARGIN_M = 0.005  # below the percentile, where a wall face's noisiest samples lie
HEIGHT_BIN_M = 0.02
FLOOR_PEAK_SHARE = 0.3  # a floor layer holds at least this share of the densest layer's points
FLOOR_SEARCH_FRACTION = 0.5  # the floor is searched in the lowest half of the scan's height
FLOOR_BAND_M = 0.03  # points this close to the floor layer measure its height
FLOOR_MARGIN_M = 0.0185  # origin below the floor surface: where a clean scan's lowest floor points lie
MIN_FRAMING_POINTS = 64  # fewer points than this: keep the minimum corner
FLOOR_CONTRAST = 3.0  # the floor layer is this many times denser than the layers it is searched among
COMPONENT_CELL_M = 0.2
COMPONENT_KEEP_SHARE = 0.2  # parts with at least this share of the largest part's points are kept
MAX_COMPONENT_CELLS = 1 << 24  # a dense occupancy grid larger than this uses coarser cells


@dataclass(frozen=True)
class Framing:
    """The grid origin (metres) and which input samples stay on the grid."""

    origin: tuple[float, float, float]
    keep: list[np.ndarray | None]  # per input: bool mask, or None when every sample stays
    floor_found: bool

    def dropped(self) -> int:
        return sum(int(k.size - np.count_nonzero(k)) for k in self.keep if k is not None)


def isolated_mask(xyz: np.ndarray, cell: float = NEIGHBOUR_CELL_M, min_neighbours: int = MIN_NEIGHBOURS) -> np.ndarray:
    """True for points with fewer than ``min_neighbours`` points in their 3 x 3 x 3 cell block."""
    cells = np.floor((xyz - xyz.min(axis=0)) / cell).astype(np.int64) + 1
    span = cells.max(axis=0) + 2
    keys = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]
    unique, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    around = np.zeros(len(unique), np.int64)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                shifted = unique + (dx * span[1] + dy) * span[2] + dz
                at = np.searchsorted(unique, shifted)
                at = np.minimum(at, len(unique) - 1)
                found = unique[at] == shifted
                around += np.where(found, counts[at], 0)
    return around[inverse.reshape(-1)] < min_neighbours


def main_parts_mask(xyz: np.ndarray) -> np.ndarray:
    """True for points in the scan's largest connected part or in parts nearly as large."""
    if len(xyz) < MIN_FRAMING_POINTS:
        return np.ones(len(xyz), bool)
    lo = xyz.min(axis=0)
    cell = COMPONENT_CELL_M
    while np.prod(np.ceil((xyz.max(axis=0) - lo) / cell) + 1) > MAX_COMPONENT_CELLS:
        cell *= 2
    cells = np.floor((xyz - lo) / cell).astype(np.int64)
    occupied = np.zeros(tuple(cells.max(axis=0) + 1), bool)
    occupied[cells[:, 0], cells[:, 1], cells[:, 2]] = True
    labels, count = ndimage.label(occupied, structure=np.ones((3, 3, 3), bool))
    if count <= 1:
        return np.ones(len(xyz), bool)
    point_label = labels[cells[:, 0], cells[:, 1], cells[:, 2]]
    sizes = np.bincount(point_label, minlength=count + 1)
    sizes[0] = 0
    return sizes[point_label] >= COMPONENT_KEEP_SHARE * sizes.max()


def floor_height(z: np.ndarray) -> float | None:
    """Height of the lowest dense horizontal layer of ``z`` (a floor), or None when none stands out."""
    lo, hi = np.quantile(z, [0.001, 0.999])
    if hi - lo < 4 * HEIGHT_BIN_M:
        return None
    top = lo + FLOOR_SEARCH_FRACTION * (hi - lo)
    low = z[(z >= lo - HEIGHT_BIN_M) & (z <= top)]
    counts, edges = np.histogram(low, bins=max(int(np.ceil((top - lo) / HEIGHT_BIN_M)), 1),
                                 range=(lo - HEIGHT_BIN_M, top))
    if counts.max() < max(MIN_FRAMING_POINTS // 2, 0.02 * len(z)):
        return None
    dense = np.nonzero(counts >= FLOOR_PEAK_SHARE * counts.max())[0][0]
    # walk up to the layer's own peak (the first dense bin may be its lower shoulder)
    while dense + 1 < len(counts) and counts[dense + 1] > counts[dense]:
        dense += 1
    others = np.delete(counts, np.arange(max(dense - 2, 0), min(dense + 3, len(counts))))
    if others.size and counts[dense] < FLOOR_CONTRAST * max(float(others.mean()), 1.0):
        return None  # no layer stands out: an object scan or a blob, not a floor
    centre = (edges[dense] + edges[dense + 1]) / 2
    band = low[np.abs(low - centre) <= FLOOR_BAND_M]
    return float(np.median(band))


def robust_framing(*xyz_arrays: np.ndarray | None) -> Framing:
    """The origin of the grid for these inputs (any of them may be None) and what stays on it."""
    present = [np.asarray(a, np.float64) for a in xyz_arrays if a is not None and len(a)]
    if not present:
        return Framing((0.0, 0.0, 0.0), [None for _ in xyz_arrays], False)
    union = np.concatenate(present)
    if len(union) < MIN_FRAMING_POINTS:
        return Framing(tuple(float(v) for v in union.min(axis=0)), [None for _ in xyz_arrays], False)
    isolated = isolated_mask(union)
    isolated[~isolated] = ~main_parts_mask(union[~isolated])
    bulk = union[~isolated]
    if len(bulk) < MIN_FRAMING_POINTS:
        bulk = union
    plan = np.quantile(bulk[:, :2], PLAN_QUANTILE, axis=0) - PLAN_MARGIN_M
    floor = floor_height(bulk[:, 2])
    z0 = floor - FLOOR_MARGIN_M if floor is not None else float(np.quantile(bulk[:, 2], PLAN_QUANTILE)) - PLAN_MARGIN_M
    origin = np.array([plan[0], plan[1], z0])
    keep: list[np.ndarray | None] = []
    at = 0
    for a in xyz_arrays:
        if a is None or not len(a):
            keep.append(None)
            continue
        rows = slice(at, at + len(a))
        at += len(a)
        mask = (union[rows] >= origin).all(axis=1) & ~isolated[rows]
        keep.append(None if mask.all() else mask)
    return Framing(tuple(float(v) for v in origin), keep, floor is not None)
