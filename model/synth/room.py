"""The room shell: floor polygon (rectangle or L), walls around it, floor slab and ceiling.

Everything here is in the *room frame*: the floor polygon spans [0, W] x [0, D] with the L's
notch (if any) cut from the (W, D) corner, z = 0 under the floor slab. The scene later
rotates and shifts the whole room into the world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .colors import pick_color
from .config import SynthConfig
from .parts import FACE_NZ, FACE_PY, FACE_PZ, Symmetry, Template, box_part, normalised


@dataclass(frozen=True)
class WallEdge:
    """One wall's inner face: from ``start`` to ``end`` (counter-clockwise around the floor)."""

    start: np.ndarray  # [2] room frame
    end: np.ndarray  # [2]

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def direction(self) -> np.ndarray:
        return (self.end - self.start) / self.length

    @property
    def inward(self) -> np.ndarray:
        """Left of the direction of travel, i.e. into the room for a counter-clockwise polygon."""
        d = self.direction
        return np.array([-d[1], d[0]])

    @property
    def yaw(self) -> float:
        d = self.direction
        return math.atan2(d[1], d[0])


@dataclass(frozen=True)
class RoomShape:
    width: float  # W, along room x
    depth: float  # D, along room y
    notch: tuple[float, float] | None  # (cut width, cut depth) at the (W, D) corner
    wall_height: float  # floor top to ceiling
    floor_top: float
    has_ceiling: bool

    def polygon(self) -> np.ndarray:
        """Floor outline [V, 2], counter-clockwise, starting at the origin corner."""
        w, d = self.width, self.depth
        if self.notch is None:
            return np.array([[0, 0], [w, 0], [w, d], [0, d]], np.float64)
        cw, cd = self.notch
        return np.array([[0, 0], [w, 0], [w, d - cd], [w - cw, d - cd], [w - cw, d], [0, d]], np.float64)

    def floor_rects(self) -> list[tuple[float, float, float, float]]:
        """The floor as disjoint axis-aligned rectangles (x0, y0, x1, y1)."""
        w, d = self.width, self.depth
        if self.notch is None:
            return [(0.0, 0.0, w, d)]
        cw, cd = self.notch
        return [(0.0, 0.0, w, d - cd), (0.0, d - cd, w - cw, d)]

    def edges(self) -> list[WallEdge]:
        poly = self.polygon()
        return [WallEdge(poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly))]

    def contains_rect(self, x0: float, y0: float, x1: float, y1: float, margin: float = 0.0) -> bool:
        """Whether an axis-aligned rectangle lies on the floor (at least ``margin`` from the walls)."""
        if x0 < margin or y0 < margin or x1 > self.width - margin or y1 > self.depth - margin:
            return False
        if self.notch is None:
            return True
        cw, cd = self.notch
        return not (x1 > self.width - cw - margin and y1 > self.depth - cd - margin)


# v3 room types with their own floor sizes (m): (one side, the other side), capped by room_max_side
ROOM_SIDES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "kitchen": ((2.4, 5.5), (2.4, 5.5)),
    "bathroom": ((1.7, 3.4), (1.7, 3.4)),
    "hallway": ((1.1, 2.0), (3.0, 7.0)),
}


def draw_shape(rng: np.random.Generator, cfg: SynthConfig, room_yaw: float, room_type: str | None = None) -> RoomShape:
    """Random room dimensions whose rotated outline (walls included) fits ``max_extent_xy``.

    The v3 room types of ``ROOM_SIDES`` draw their sides from their own ranges (a hallway is
    narrow and long, either way round) instead of ``room_min_side``..``room_max_side``.
    """
    if room_type in ROOM_SIDES:
        (a0, a1), (b0, b1) = ROOM_SIDES[room_type]
        w = float(rng.uniform(min(a0, cfg.room_max_side), min(a1, cfg.room_max_side)))
        d = float(rng.uniform(min(b0, cfg.room_max_side), min(b1, cfg.room_max_side)))
        if rng.random() < 0.5:
            w, d = d, w
    else:
        w = float(rng.uniform(cfg.room_min_side, cfg.room_max_side))
        d = float(rng.uniform(cfg.room_min_side, cfg.room_max_side))
    outer = 2 * cfg.wall_thickness + 2 * cfg.room_margin_range[1]
    c, s = abs(math.cos(room_yaw)), abs(math.sin(room_yaw))
    extent = max(w * c + d * s, w * s + d * c)
    limit = cfg.max_extent_xy - outer * (c + s)
    if extent > limit:
        w, d = w * limit / extent, d * limit / extent
    notch = None
    if rng.random() < cfg.l_shape_probability and min(w, d) >= 3.5:
        notch = (float(w * rng.uniform(0.3, 0.5)), float(d * rng.uniform(0.3, 0.5)))
    height = float(rng.uniform(*cfg.wall_height_range))
    return RoomShape(w, d, notch, height, cfg.floor_thickness, bool(rng.random() < cfg.ceiling_probability))


def floor_template(rng: np.random.Generator, shape: RoomShape) -> Template:
    color = pick_color(rng, "floor")
    parts = [box_part(x0, x1, y0, y1, 0.0, shape.floor_top, color, faces=FACE_PZ) for x0, y0, x1, y1 in shape.floor_rects()]
    return normalised("floor", parts, Symmetry.QUARTER)


def ceiling_template(rng: np.random.Generator, shape: RoomShape, thickness: float) -> Template:
    color = pick_color(rng, "ceiling")
    parts = [box_part(x0, x1, y0, y1, 0.0, thickness, color, faces=FACE_NZ) for x0, y0, x1, y1 in shape.floor_rects()]
    return normalised("ceiling", parts, Symmetry.QUARTER)


def wall_templates(rng: np.random.Generator, shape: RoomShape, thickness: float) -> list[tuple[Template, np.ndarray]]:
    """One thin box per edge, outside the floor polygon, with its base-centre position (room frame).

    At convex corners a wall is lengthened by the thickness so the corner is closed; at the
    L's inner (reflex) corner it is not, or it would poke into the room.
    """
    color = pick_color(rng, "wall")
    edges = shape.edges()
    n = len(edges)
    height = shape.floor_top + shape.wall_height + (thickness if shape.has_ceiling else 0.0)
    out = []
    for i, edge in enumerate(edges):
        prev_d, next_d = edges[i - 1].direction, edges[(i + 1) % n].direction
        d = edge.direction
        convex_start = prev_d[0] * d[1] - prev_d[1] * d[0] > 0
        convex_end = d[0] * next_d[1] - d[1] * next_d[0] > 0
        ext0 = thickness if convex_start else 0.0
        ext1 = thickness if convex_end else 0.0
        length = edge.length + ext0 + ext1
        part = box_part(-length / 2, length / 2, -thickness, 0.0, 0.0, height, color, faces=FACE_PY)
        template = normalised("wall", [part], Symmetry.NONE)
        mid_along = (ext1 - ext0) / 2 + edge.length / 2
        center = edge.start + d * mid_along - edge.inward * (thickness / 2)
        out.append((template, np.array([center[0], center[1], 0.0])))
    return out
