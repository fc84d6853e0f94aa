"""Fit a decoded object's box to the scan samples seen of it (the ``observed`` box convention).

Why: a language model writes each class's usual size; the scan shows the object's real one. The
project's box convention (``schemas/box_convention.py``) is the tight box, at the object's yaw, of
the samples seen of it, so a decoded box can be measured against the scan instead of guessed.

For one decoded box, in its own yaw frame, on the occupied cells grounding already holds:

* the *search box* is the decoded box grown per side by MARGIN_SHARE of its extent, at least
  MARGIN_MIN and at most MARGIN_MAX: room for the object's real faces when the size is off;
* samples of the room shell are left out: everything up to FLOOR_CLEARANCE above the floor (the
  floor is in every floor-standing object's box) and everything within SHELL_CLEARANCE of a
  decoded wall, door, window or ceiling (a box decoded too large pokes into the wall it stands
  against; the wall's samples must not hold it there). Samples inside another decoded object's
  box are left out only outside the decoded box: an object that touches a neighbour (a chair
  under a table, a sink in a counter) keeps the face it has there;
* with at least MIN_SAMPLES samples left, each face moves to a robust extent of them (the
  LOW_PERCENTILE / HIGH_PERCENTILE sample along the axis, weighted by samples per cell, plus half
  a cell: a cell centre lies inside the sample it stands for); an axis whose fitted extent falls
  outside MIN_SCALE..MAX_SCALE of the decoded one keeps its decoded faces;
* an object whose bottom is within FLOOR_SNAP of the floor stands on it: its bottom face is the
  floor's height (its samples there were left out with the floor).

The yaw is the decoded one. Walls, floors, ceilings, doors and windows are not fitted: they are the
shell the others are fitted against.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from graphwrit3r.model.geometry.box import Box

from .evidence import ScanCells

SHELL_LABELS = frozenset({"wall", "floor", "ceiling", "door", "window"})
MARGIN_SHARE = 0.25
MARGIN_MIN = 0.05
MARGIN_MAX = 0.3
FLOOR_CLEARANCE = 0.05
FLOOR_SNAP = 0.15
SHELL_CLEARANCE = 0.02
MIN_SAMPLES = 40
LOW_PERCENTILE = 1.0
HIGH_PERCENTILE = 99.0
MIN_SCALE = 0.6
MAX_SCALE = 1.6


@dataclass(frozen=True)
class RoomShell:
    """What a fitted box must not take in: the floor's height and the decoded shell boxes."""

    floor_z: float | None = None
    boxes: tuple[Box, ...] = ()


def is_fitted_label(label: str) -> bool:
    """Whether an object of ``label`` is fitted (furniture-like), not part of the room shell."""
    return label.strip().lower() not in SHELL_LABELS


def fit_box(box: Box, cells: ScanCells, shell: RoomShell, others: Sequence[Box] = ()) -> Box | None:
    """``box`` with its faces moved onto the scan samples of its object; None when the scan cannot say."""
    size = np.asarray(box.size, np.float64)
    half = size / 2
    margin = np.clip(MARGIN_SHARE * size, MARGIN_MIN, MARGIN_MAX)
    xyz, counts = cells.near(box, float(margin.max()))
    if not len(xyz):
        return None
    local = np.c_[box.to_local_xy(xyz[:, :2]), xyz[:, 2] - box.center[2]]
    searched = np.all(np.abs(local) <= half + margin, axis=1)
    xyz, local, counts = xyz[searched], local[searched], counts[searched]
    own = np.all(np.abs(local) <= half + cells.cell_size / 2, axis=1)
    keep = np.ones(len(xyz), bool)
    if shell.floor_z is not None:
        keep &= xyz[:, 2] > shell.floor_z + FLOOR_CLEARANCE
    for other in shell.boxes:
        keep &= ~_inside(other, xyz, SHELL_CLEARANCE)
    claimed = np.zeros(len(xyz), bool)
    for other in others:
        claimed |= _inside(other, xyz, 0.0)
    keep &= own | ~claimed
    local, counts = local[keep], counts[keep]
    if counts.sum() < MIN_SAMPLES:
        return None
    lo, hi = -half.copy(), half.copy()
    pad = cells.cell_size / 2
    for axis in range(3):
        low, high = _weighted_percentiles(local[:, axis], counts, (LOW_PERCENTILE, HIGH_PERCENTILE))
        new_lo, new_hi = max(low - pad, -half[axis] - margin[axis]), min(high + pad, half[axis] + margin[axis])
        if axis == 2 and shell.floor_z is not None and box.bottom <= shell.floor_z + FLOOR_SNAP:
            new_lo = shell.floor_z - box.center[2]
        if MIN_SCALE * size[axis] <= new_hi - new_lo <= MAX_SCALE * size[axis]:
            lo[axis], hi[axis] = new_lo, new_hi
    mid = (lo + hi) / 2
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    center = (box.center[0] + c * mid[0] - s * mid[1], box.center[1] + s * mid[0] + c * mid[1], box.center[2] + mid[2])
    return Box(tuple(map(float, center)), tuple(map(float, hi - lo)), box.yaw)


def _inside(box: Box, xyz: np.ndarray, clearance: float) -> np.ndarray:
    """Rows of ``xyz`` inside ``box`` grown by ``clearance`` on every side."""
    vertical = (xyz[:, 2] >= box.bottom - clearance) & (xyz[:, 2] <= box.top + clearance)
    return vertical & box.contains_xy(xyz[:, :2], clearance)


def _weighted_percentiles(values: np.ndarray, weights: np.ndarray, percents: Sequence[float]) -> list[float]:
    """Percentiles of ``values`` where each value counts ``weights`` times (samples per cell)."""
    order = np.argsort(values, kind="stable")
    cumulative = np.cumsum(weights[order])
    total = cumulative[-1]
    picks = np.searchsorted(cumulative, [p / 100 * total for p in percents], side="left")
    return [float(values[order][min(int(i), len(values) - 1)]) for i in picks]
