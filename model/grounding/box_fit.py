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
* the object is the connected pieces of those samples (cells on a grid of PIECE_GAP_CELLS cells
  touching) that hold at least PIECE_SHARE of the samples inside the decoded box: clutter in the
  search box that does not touch the object (a bin beside a desk, an undecoded stool) is not
  taken in;
* with at least MIN_SAMPLES samples left, each face moves to a robust extent of them (the
  LOW_PERCENTILE / HIGH_PERCENTILE sample along the axis, weighted by samples per cell, plus half
  a cell: a cell centre lies inside the sample it stands for); an axis whose fitted extent falls
  outside MIN_SCALE..MAX_SCALE of the decoded one keeps its last plausible faces;
* where the object's samples reach a side of the search box (it goes on past it: a decoded size
  far too small), that side's margin doubles, up to GROWN_MARGIN_MAX, and the fit runs again, at
  most GROW_STEPS times; the floor side never grows;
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
from scipy import ndimage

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
MAX_SCALE = 2.0
GROW_STEPS = 2
GROWN_MARGIN_MAX = 0.6
PIECE_GAP_CELLS = 2
PIECE_SHARE = 0.2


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
    below, above = margin.copy(), margin.copy()
    lo, hi = -half.copy(), half.copy()
    for step in range(GROW_STEPS + 1):
        faces = _measured_faces(box, cells, shell, others, below, above)
        if faces is None:
            if step == 0:
                return None
            break
        low, high, reached_low, reached_high = faces
        if shell.floor_z is not None and box.bottom <= shell.floor_z + FLOOR_SNAP:
            low[2] = shell.floor_z - box.center[2]
        plausible = (high - low >= MIN_SCALE * size) & (high - low <= MAX_SCALE * size)
        lo, hi = np.where(plausible, low, lo), np.where(plausible, high, hi)  # an implausible axis keeps its last faces
        if not (reached_low.any() or reached_high.any()):
            break
        below = np.where(reached_low, np.minimum(2 * below, GROWN_MARGIN_MAX), below)
        above = np.where(reached_high, np.minimum(2 * above, GROWN_MARGIN_MAX), above)
    mid = (lo + hi) / 2
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    center = (box.center[0] + c * mid[0] - s * mid[1], box.center[1] + s * mid[0] + c * mid[1], box.center[2] + mid[2])
    return Box(tuple(map(float, center)), tuple(map(float, hi - lo)), box.yaw)


def _measured_faces(
    box: Box, cells: ScanCells, shell: RoomShell, others: Sequence[Box], below: np.ndarray, above: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The object's faces in the box's frame within the search box (``below``/``above`` past each face), and
    which faces its samples reach the search box's at (the object may go on past them); None when too few."""
    half = np.asarray(box.size, np.float64) / 2
    xyz, counts = cells.near(box, float(max(below.max(), above.max())))
    if not len(xyz):
        return None
    local = np.c_[box.to_local_xy(xyz[:, :2]), xyz[:, 2] - box.center[2]]
    searched = np.all((local >= -half - below) & (local <= half + above), axis=1)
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
    local, counts, own = local[keep], counts[keep], own[keep]
    if counts.sum() < MIN_SAMPLES:
        return None
    piece = _object_pieces(local, counts, own, PIECE_GAP_CELLS * cells.cell_size)
    # a sparse scan breaks into bits, a box inside its object holds none of it: then all samples, no growing
    connected = own.any() and counts[piece].sum() >= MIN_SAMPLES
    if connected:
        local, counts = local[piece], counts[piece]
    low, high = np.empty(3), np.empty(3)
    for axis in range(3):
        low[axis], high[axis] = _weighted_percentiles(local[:, axis], counts, (LOW_PERCENTILE, HIGH_PERCENTILE))
    pad = cells.cell_size / 2
    low, high = np.maximum(low - pad, -half - below), np.minimum(high + pad, half + above)
    reached_low = connected & (local.min(axis=0) <= -half - below + cells.cell_size)
    reached_high = connected & (local.max(axis=0) >= half + above - cells.cell_size)
    reached_low[2] = False  # below the box is the floor (left out) or what it stands on, not more of it
    return low, high, reached_low, reached_high


def _object_pieces(local: np.ndarray, counts: np.ndarray, own: np.ndarray, gap: float) -> np.ndarray:
    """Rows in the connected pieces (cells on a ``gap`` grid touching) that hold at least PIECE_SHARE of the
    samples inside the decoded box: the object, without the clutter its search box also takes in."""
    grid_index = np.floor((local - local.min(axis=0)) / gap).astype(np.int64)
    occupied = np.zeros(grid_index.max(axis=0) + 1, bool)
    occupied[tuple(grid_index.T)] = True
    labels, _ = ndimage.label(occupied, structure=np.ones((3, 3, 3), bool))
    piece = labels[tuple(grid_index.T)]
    inside = np.bincount(piece, weights=counts * own)
    return inside[piece] >= PIECE_SHARE * max(inside.sum(), 1.0)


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
