"""Synthetic floor plans with known rooms: floor samples, walls, and door openings (lintel above)."""

from __future__ import annotations

import numpy as np

WALL_HEIGHT = 2.6
DOOR_TOP = 2.1


def plan_cloud(rooms, doors=(), density: float = 150.0, seed: int = 0, furniture=()):
    """Samples of axis-aligned rooms ``(x0, y0, x1, y1)`` with walls on every side.

    ``doors`` are ``(x0, y0, x1, y1)`` boxes in plan: wall samples inside them are kept only above
    ``DOOR_TOP`` (the lintel). ``furniture`` boxes ``(x0, y0, x1, y1, height)`` add low solids.
    """
    rng = np.random.default_rng(seed)
    parts = []
    for x0, y0, x1, y1 in rooms:
        n = int((x1 - x0) * (y1 - y0) * density)
        parts.append(np.c_[rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.normal(0, 0.003, n)])
        for ax, ay, bx, by in ((x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)):
            length = np.hypot(bx - ax, by - ay)
            m = int(length * WALL_HEIGHT * density)
            s = rng.random(m)
            parts.append(np.c_[ax + s * (bx - ax), ay + s * (by - ay), rng.random(m) * WALL_HEIGHT])
    for x0, y0, x1, y1, h in furniture:
        n = int((x1 - x0) * (y1 - y0) * density * 2)
        parts.append(np.c_[rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(0.0, h, n)])
    xyz = np.concatenate(parts)
    for x0, y0, x1, y1 in doors:
        inside = (xyz[:, 0] >= x0) & (xyz[:, 0] <= x1) & (xyz[:, 1] >= y0) & (xyz[:, 1] <= y1)
        xyz = xyz[~(inside & (xyz[:, 2] > 0.02) & (xyz[:, 2] < DOOR_TOP))]
    return xyz.astype(np.float32)


def two_rooms(door_width: float = 0.9):
    """Two 5 m x 4 m rooms side by side, one wall between them at x = 5 with a door in it."""
    rooms = [(0.0, 0.0, 5.0, 4.0), (5.0, 0.0, 10.0, 4.0)]
    door = (4.9, 1.5, 5.1, 1.5 + door_width)
    return rooms, plan_cloud(rooms, [door])
