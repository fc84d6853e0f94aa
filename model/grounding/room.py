"""Does the scan look like a room at all? A floor plane and walls, read off the occupied cells.

Why: a scan that is not a room (one object, an outdoor splat) still gets a room from a model
trained on rooms. The graph then says so with a warning instead of presenting an invented room.

* floor: the densest horizontal layer (FLOOR_LAYER thick) in the lowest FLOOR_SEARCH of the
  scan's height, found when its cells cover at least FLOOR_COVER of the scan's plan (on a
  PLAN_CELL grid, over the occupied columns) and at least FLOOR_MIN_AREA;
* walls: with the plan turned onto the walls' direction (``model/preprocess/wall_alignment.py``), plan columns
  whose occupied WALL_LAYER slices above the floor (or the scan's bottom) add up to at least
  WALL_HEIGHT (slices, not the span from lowest to highest sample: under a scanned ceiling every
  column spans floor to ceiling, a wall's column is filled all the way up) and that reach
  WALL_REACH of the way up to the scan's top (a car's side or a fence in a yard with trees is
  not the yard's wall), that
  are thin (no tall column WALL_THICK_CELLS away on either side across the run) and lie in a
  straight run of at least WALL_RUN_CELLS such columns; walls are found when those add up to
  WALL_MIN_LENGTH. Bushes, people and furniture are tall too, but not thin straight runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from graphwrit3r.model.preprocess.wall_alignment import estimate_wall_yaw, turn_about_z

PLAN_CELL = 0.25
FLOOR_LAYER = 0.1
FLOOR_SEARCH = 0.3
FLOOR_COVER = 0.3
FLOOR_MIN_AREA = 2.0
WALL_HEIGHT = 1.5
WALL_LAYER = 0.1
WALL_REACH = 0.6
WALL_MIN_LENGTH = 4.0
WALL_THICK_CELLS = 2
WALL_RUN_CELLS = 6


@dataclass(frozen=True)
class RoomStructure:
    floor: bool
    floor_z: float | None
    wall_length: float  # metres of plan columns tall enough to be wall

    @property
    def walls(self) -> bool:
        return self.wall_length >= WALL_MIN_LENGTH

    @property
    def is_room(self) -> bool:
        return self.floor and self.walls


def room_structure(centers: np.ndarray, wall_yaw: float | None = None) -> RoomStructure:
    """Floor and walls of the scan whose occupied cell centres (metres, z up) are ``centers``.

    ``wall_yaw``: the walls' direction when the caller has measured it already (the writer does,
    to align the scan); None measures it on ``centers``, most of this function's cost.
    """
    xyz = np.asarray(centers, np.float64).reshape(-1, 3)
    if len(xyz) == 0:
        return RoomStructure(False, None, 0.0)
    xyz = turn_about_z(xyz, -(estimate_wall_yaw(xyz) if wall_yaw is None else wall_yaw))
    z = xyz[:, 2]
    bottom, top = np.percentile(z, [0.5, 99.5])
    plan = np.floor(xyz[:, :2] / PLAN_CELL).astype(np.int64)
    plan -= plan.min(axis=0)
    shape = plan.max(axis=0) + 1
    column = plan[:, 0] * shape[1] + plan[:, 1]
    floor_z, covered = _floor_layer(z, column, bottom, top)
    floor = covered >= FLOOR_COVER * len(np.unique(column)) and covered * PLAN_CELL**2 >= FLOOR_MIN_AREA
    base = floor_z if floor else bottom
    above = z >= base - WALL_LAYER / 2
    layer = np.floor((z[above] - base) / WALL_LAYER).astype(np.int64) + 1
    layers = np.unique(column[above] * (int(layer.max(initial=0)) + 1) + layer)  # occupied (column, layer) pairs
    occupied = np.bincount(layers // (int(layer.max(initial=0)) + 1), minlength=int(shape[0] * shape[1]))
    highest = np.full(int(shape[0] * shape[1]), -np.inf)
    np.maximum.at(highest, column, z)
    tall = (occupied * WALL_LAYER >= WALL_HEIGHT) & (highest >= base + WALL_REACH * (top - base))
    wall = _thin_runs(tall.reshape(int(shape[0]), int(shape[1])))
    return RoomStructure(bool(floor), floor_z if floor else None, float(wall.sum() * PLAN_CELL))


def _floor_layer(z: np.ndarray, column: np.ndarray, bottom: float, top: float) -> tuple[float | None, int]:
    """The centre height of the horizontal layer in the scan's lowest part covering most plan columns, and that count."""
    search_top = bottom + FLOOR_SEARCH * max(top - bottom, FLOOR_LAYER)
    best, floor_z = 0, None
    for lo in np.arange(bottom, max(search_top, bottom + FLOOR_LAYER) + 1e-9, FLOOR_LAYER / 2):
        covered = len(np.unique(column[(z >= lo) & (z < lo + FLOOR_LAYER)]))
        if covered > best:
            best, floor_z = covered, float(lo + FLOOR_LAYER / 2)
    return floor_z, best


def _thin_runs(tall: np.ndarray) -> np.ndarray:
    """Tall plan cells in straight, thin runs along x or y (walls seen from above)."""
    k = WALL_THICK_CELLS
    padded = np.pad(tall, k)
    out = np.zeros_like(tall)
    for axis in (0, 1):  # the run goes along ``axis``; thinness is checked across it
        across = 1 - axis
        before = np.take(padded, range(0, padded.shape[across] - 2 * k), axis=across)
        after = np.take(padded, range(2 * k, padded.shape[across]), axis=across)
        before = np.take(before, range(k, k + tall.shape[axis]), axis=axis)
        after = np.take(after, range(k, k + tall.shape[axis]), axis=axis)
        thin = tall & ~before & ~after
        structure = np.zeros((3, 3), bool)
        structure[1, :] = axis == 1
        structure[:, 1] = axis == 0
        structure[1, 1] = True
        labels, _ = ndimage.label(thin, structure=structure)
        if labels.max() == 0:
            continue
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        out |= sizes[labels] >= WALL_RUN_CELLS
    return out
