"""From the room frame to the world frame: rotate the whole room by its yaw, shift it into
positive coordinates, and turn every placed template into world boxes.

The object's box in the graph is its template's bounding box with the yaw folded by the
object's symmetry (see :func:`geometry.fold_symmetric_yaw`), so it is predictable from geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from graphwrit3r.model.geometry.box import Box

from .geometry import fold_symmetric_yaw, rotate_xy
from .layout import Placed, RoomLayout
from .parts import Kind, Part, Symmetry
from .room import WallEdge


@dataclass(frozen=True)
class WorldObject:
    """One object in the world frame, with its parts (boxes sharing the object's true yaw)."""

    label: str
    kind: Kind
    box: Box  # canonical box of the scene graph
    parts: tuple[Box, ...]
    part_specs: tuple[Part, ...]  # colour, density and sampled faces of each part
    parent: int | None  # index into the same object list
    wall: int | None  # index into the wall edge list (walls and wall items)
    has_front: bool = False  # the box's +y side is the object's front (Symmetry.NONE)


@dataclass(frozen=True)
class RoomFrame:
    """The rigid transform room frame -> world: x_w = R(yaw) (x_r - pivot) + shift."""

    yaw: float
    pivot: np.ndarray  # [2]
    shift: np.ndarray  # [2]

    def xy(self, room_xy: np.ndarray) -> np.ndarray:
        return rotate_xy(np.asarray(room_xy, np.float64) - self.pivot, self.yaw) + self.shift


def room_frame(layout: RoomLayout, room_yaw: float, thickness: float, margin: float) -> RoomFrame:
    """Rotate about the floor's centre, then shift so the walls' outer corners start at ``margin``."""
    shape = layout.shape
    pivot = np.array([shape.width / 2, shape.depth / 2])
    t = thickness
    corners = np.array([[-t, -t], [shape.width + t, -t], [shape.width + t, shape.depth + t], [-t, shape.depth + t]])
    rotated = rotate_xy(corners - pivot, room_yaw)
    return RoomFrame(room_yaw, pivot, margin - rotated.min(axis=0))


def to_world(layout: RoomLayout, frame: RoomFrame) -> list[WorldObject]:
    return [_world_object(p, frame) for p in layout.objects]


def clutter_to_world(layout: RoomLayout, frame: RoomFrame) -> list[WorldObject]:
    """The layout's unlabelled clutter in the world frame (no parent: it is in no graph)."""
    return [replace(_world_object(p, frame), parent=None) for p in layout.clutter]


def _world_object(p: Placed, frame: RoomFrame) -> WorldObject:
    yaw = frame.yaw + p.yaw
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    parts = []
    for part in p.template.parts:
        local = np.asarray(part.center)
        room_xy = p.position[:2] + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
        wxy = frame.xy(room_xy)
        parts.append(Box((float(wxy[0]), float(wxy[1]), float(p.position[2] + local[2])), part.size, yaw))
    size = p.template.size
    wxy = frame.xy(p.position[:2])
    folded_yaw, folded_size = fold_symmetric_yaw(yaw, size, p.template.symmetry.value)
    box = Box((float(wxy[0]), float(wxy[1]), float(p.position[2] + size[2] / 2)), folded_size, folded_yaw)
    return WorldObject(p.template.label, p.kind, box, tuple(parts), p.template.parts, p.parent, p.wall,
                       p.template.symmetry == Symmetry.NONE)


def world_edges(edges: list[WallEdge], frame: RoomFrame) -> list[WallEdge]:
    return [WallEdge(frame.xy(e.start), frame.xy(e.end)) for e in edges]
