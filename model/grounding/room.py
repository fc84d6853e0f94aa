"""Does the scan look like a room at all? A floor plane and walls, read off the occupied cells.

Why: a scan that is not a room (one object, an outdoor splat) still gets a room from a model
trained on rooms. The graph then says so with a warning instead of presenting an invented room.

* floor: the densest horizontal layer (FLOOR_LAYER thick) in the lowest FLOOR_SEARCH of the
  scan's height, found when its cells cover at least FLOOR_COVER of the scan's plan (on a
  PLAN_CELL grid, over the occupied columns) and at least FLOOR_MIN_AREA;
* walls: plan columns whose occupied height spans at least WALL_HEIGHT above the floor (or the
  scan's bottom); walls are found when such columns add up to WALL_MIN_LENGTH of wall.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PLAN_CELL = 0.25
FLOOR_LAYER = 0.1
FLOOR_SEARCH = 0.3
FLOOR_COVER = 0.3
FLOOR_MIN_AREA = 2.0
WALL_HEIGHT = 1.5
WALL_MIN_LENGTH = 4.0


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


def room_structure(centers: np.ndarray) -> RoomStructure:
    """Floor and walls of the scan whose occupied cell centres (metres, z up) are ``centers``."""
    xyz = np.asarray(centers, np.float64).reshape(-1, 3)
    if len(xyz) == 0:
        return RoomStructure(False, None, 0.0)
    z = xyz[:, 2]
    bottom, top = np.percentile(z, [0.5, 99.5])
    plan = np.floor(xyz[:, :2] / PLAN_CELL).astype(np.int64)
    plan -= plan.min(axis=0)
    column = plan[:, 0] * (int(plan[:, 1].max()) + 1) + plan[:, 1]
    columns = np.unique(column)
    floor_z = None
    floor = False
    search_top = bottom + FLOOR_SEARCH * max(top - bottom, FLOOR_LAYER)
    layers = np.arange(bottom, max(search_top, bottom + FLOOR_LAYER) + 1e-9, FLOOR_LAYER / 2)
    best = 0
    for lo in layers:
        in_layer = (z >= lo) & (z < lo + FLOOR_LAYER)
        covered = len(np.unique(column[in_layer]))
        if covered > best:
            best, floor_z = covered, float(lo + FLOOR_LAYER / 2)
    if floor_z is not None:
        floor = best >= FLOOR_COVER * len(columns) and best * PLAN_CELL**2 >= FLOOR_MIN_AREA
    base = floor_z if floor else bottom
    order = np.argsort(column, kind="stable")
    starts = np.r_[0, np.nonzero(np.diff(column[order]))[0] + 1]
    heights = np.maximum.reduceat(z[order], starts) - np.maximum(np.minimum.reduceat(z[order], starts), base)
    wall_length = float((heights >= WALL_HEIGHT).sum() * PLAN_CELL)
    return RoomStructure(floor, floor_z if floor else None, wall_length)
