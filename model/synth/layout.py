"""Furnishing a room: doors, windows, curtains, furniture groups, pictures and small objects.

Placement is bounded rejection sampling in the room frame, where collisions are plain AABB
tests against one numpy array (the AABB of a turned footprint for the few free-standing pieces
that generator v3 turns off the room axes; everything else has a yaw multiple of pi/2). The
number of objects follows a per-scene budget (the structure plus 5-18, clipped to
``min_objects``..``max_objects``): structure first, then doors and windows, furniture, wall
decorations, and small objects to fill up. Generator v3 (see :mod:`config`) adds per-object
sizes (:mod:`sizes`), free-standing pieces at random yaws, shelves with mixed or no contents
and unlabelled clutter (:mod:`clutter`), each behind a config field whose default draws nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import catalog, clutter
from .config import SynthConfig
from .parts import Kind, Surface, Template
from .room import RoomShape, WallEdge, ceiling_template, floor_template, wall_templates
from .sizes import resized, size_factors

HALF_PI = math.pi / 2
CLEARANCE = 0.03  # free gap kept between furniture pieces
CLUTTER_OWNER = -2  # obstacle owner of clutter (no object index)


@dataclass
class Placed:
    """A template put in the room frame: base-centre position and yaw (a multiple of pi/2 but for
    free-standing v3 pieces)."""

    template: Template
    kind: Kind
    position: np.ndarray  # [3] room frame, the template frame's origin
    yaw: float
    parent: int | None = None  # index of the supporting object (floor, wall or furniture)
    wall: int | None = None  # index of the wall (walls and wall items)


@dataclass
class RoomLayout:
    shape: RoomShape
    objects: list[Placed] = field(default_factory=list)
    wall_indices: list[int] = field(default_factory=list)
    floor_index: int = 0
    clutter: list[Placed] = field(default_factory=list)  # sampled, never in the graph


def room_aabb(template: Template, position: np.ndarray, yaw: float) -> np.ndarray:
    """[xmin, ymin, zmin, xmax, ymax, zmax] of a placed template (room frame): the AABB of its
    turned footprint (exact for a yaw multiple of pi/2)."""
    sx, sy, sz = template.size
    quarter = yaw / HALF_PI
    if abs(quarter - round(quarter)) > 1e-9:
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        sx, sy = c * sx + s * sy, s * sx + c * sy
    elif round(quarter) % 2:
        sx, sy = sy, sx
    return np.array([position[0] - sx / 2, position[1] - sy / 2, position[2],
                     position[0] + sx / 2, position[1] + sy / 2, position[2] + sz])


class Obstacles:
    """AABBs that new objects must not intersect (objects and keep-free zones), with their owners."""

    def __init__(self) -> None:
        self._boxes = np.zeros((0, 6))
        self._owners = np.zeros(0, np.int64)

    def add(self, aabb: np.ndarray, owner: int = -1) -> None:
        self._boxes = np.vstack([self._boxes, aabb[None]])
        self._owners = np.append(self._owners, owner)

    def free(self, aabb: np.ndarray, margin: float = 0.0, ignore: int | None = None) -> bool:
        b = self._boxes
        if not len(b):
            return True
        hit = ((aabb[None, :3] < b[:, 3:] + margin) & (b[:, :3] < aabb[None, 3:] + margin)).all(axis=1)
        if ignore is not None:
            hit &= self._owners != ignore
        return not bool(hit.any())


def _local_to_room(p: Placed, local: np.ndarray) -> np.ndarray:
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    return p.position + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1], local[2]])


class _Furnisher:
    """Holds the state of one room's placement; each ``add_*`` tries a bounded number of times."""

    def __init__(self, rng: np.random.Generator, cfg: SynthConfig, shape: RoomShape) -> None:
        self.rng, self.cfg, self.shape = rng, cfg, shape
        self.layout = RoomLayout(shape)
        self.obstacles = Obstacles()
        self.edges: list[WallEdge] = shape.edges()
        self.budget = cfg.max_objects  # set for real once the structure is in (see set_budget)

    # -- bookkeeping
    @property
    def count(self) -> int:
        return len(self.layout.objects)

    def furniture_count(self) -> int:
        return sum(p.kind == Kind.FURNITURE for p in self.layout.objects)

    def room_left(self, n: int = 1) -> bool:
        return self.count + n <= self.budget

    # -- templates (v3 sizes and shelf contents; with the v2 defaults they are the builders' own)
    def sized(self, template: Template) -> Template:
        cfg = self.cfg
        if cfg.size_spread == 0 and cfg.furniture_scale == 1.0:
            return template
        return resized(template, size_factors(self.rng, template, cfg.size_spread, cfg.furniture_scale))

    def furniture(self, name: str) -> Template:
        template = catalog.FURNITURE_BUILDERS[name](self.rng)
        if name == "bookshelf" and self.cfg.shelf_variety > 0:
            template = self._vary_shelf(template)
        return self.sized(template)

    def _vary_shelf(self, template: Template) -> Template:
        """Each board keeps its books, or holds a mix of things, or stays empty."""
        boards = []
        for surface in template.surfaces:
            if self.rng.random() >= self.cfg.shelf_variety:
                boards.append(surface)
            elif self.rng.random() < 0.6:
                boards.append(replace(surface, accepts=catalog.ON_SHELF_MIXED))
        return replace(template, surfaces=tuple(boards))

    def off_axis(self) -> bool:
        """Whether the next free-standing piece is turned off the room axes (v3; no draw in v2)."""
        p = self.cfg.off_axis_probability
        return p > 0 and bool(self.rng.random() < p)

    def _add(self, placed: Placed, aabb: np.ndarray | None = None) -> int:
        self.layout.objects.append(placed)
        index = len(self.layout.objects) - 1
        if aabb is not None:
            self.obstacles.add(aabb, index)
        return index

    # -- structure
    def add_structure(self) -> None:
        shape, cfg = self.shape, self.cfg
        floor = floor_template(self.rng, shape)
        fx, fy = shape.width / 2, shape.depth / 2
        self.layout.floor_index = self._add(Placed(floor, Kind.FLOOR, np.array([fx, fy, 0.0]), 0.0))
        if shape.has_ceiling:
            ceiling = ceiling_template(self.rng, shape, cfg.floor_thickness)
            z = shape.floor_top + shape.wall_height
            self._add(Placed(ceiling, Kind.CEILING, np.array([fx, fy, z]), 0.0))
        for i, (template, pos) in enumerate(wall_templates(self.rng, shape, cfg.wall_thickness)):
            idx = self._add(Placed(template, Kind.WALL, pos, self.edges[i].yaw, wall=i))
            self.layout.wall_indices.append(idx)

    def set_budget(self) -> None:
        """Objects beyond the structure (floor, walls, ceiling): 5-18 more, within the config's bounds.

        Counting from the structure (not from zero) keeps small L-shaped rooms from ending up
        with walls only.
        """
        extra = int(self.rng.integers(5, 19))
        self.budget = min(self.cfg.max_objects, max(self.cfg.min_objects, self.count + extra))

    # -- wall items
    def _wall_pose(self, wall: int, template: Template, along: float, offset: float, z: float) -> tuple[np.ndarray, float]:
        """Position of a template on wall ``wall``: ``along`` the face, ``offset`` off it (to its back)."""
        edge = self.edges[wall]
        xy = edge.start + edge.direction * along + edge.inward * (offset + template.size[1] / 2)
        return np.array([xy[0], xy[1], self.shape.floor_top + z]), edge.yaw

    def _try_wall(self, wall: int, template: Template, along: float, offset: float, z: float, kind: Kind,
                  parent: int | None, keep_free_depth: float = 0.0, check_floor: bool = False) -> int | None:
        if not self.room_left():
            return None
        pos, yaw = self._wall_pose(wall, template, along, offset, z)
        aabb = room_aabb(template, pos, yaw)
        if check_floor and not self.shape.contains_rect(aabb[0], aabb[1], aabb[3], aabb[4]):
            return None
        if not self.obstacles.free(aabb, CLEARANCE if kind == Kind.FURNITURE else 0.005):
            return None
        if keep_free_depth > 0:
            zone = self._front_zone(wall, template, along, offset, z, keep_free_depth)
            if not self.obstacles.free(zone):
                return None
        return self._add(Placed(template, kind, pos, yaw, parent=parent, wall=wall if kind == Kind.WALL_ITEM else None),
                         aabb)

    def _front_zone(self, wall: int, template: Template, along: float, offset: float, z: float, depth: float) -> np.ndarray:
        edge = self.edges[wall]
        sx, sy, sz = template.size
        a = edge.start + edge.direction * (along - sx / 2)
        b = edge.start + edge.direction * (along + sx / 2) + edge.inward * (offset + sy + depth)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        z0 = self.shape.floor_top + z
        return np.array([lo[0], lo[1], z0, hi[0], hi[1], z0 + sz])

    def _random_along(self, wall: int, width: float, margin: float = 0.1) -> float | None:
        length = self.edges[wall].length
        lo, hi = width / 2 + margin, length - width / 2 - margin
        return float(self.rng.uniform(lo, hi)) if hi > lo else None

    def add_door(self) -> None:
        for _ in range(self.cfg.placement_tries if self.room_left() else 0):
            template = catalog.door(self.rng)
            wall = int(self.rng.integers(len(self.edges)))
            along = self._random_along(wall, template.size[0], 0.15)
            if along is None:
                continue
            idx = self._try_wall(wall, template, along, template.back_offset, 0.0, Kind.WALL_ITEM,
                                 self.layout.wall_indices[wall])
            if idx is not None:
                self.obstacles.add(self._front_zone(wall, template, along, template.back_offset, 0.0, 0.9))
                return

    def add_window(self) -> int | None:
        for _ in range(self.cfg.placement_tries if self.room_left() else 0):
            template = catalog.window(self.rng)
            wall = int(self.rng.integers(len(self.edges)))
            sill = float(self.rng.uniform(0.7, 1.0))
            if sill + template.size[2] > self.shape.wall_height - 0.15:
                continue
            along = self._random_along(wall, template.size[0] + 1.0, 0.1)  # room for curtains
            if along is None:
                continue
            idx = self._try_wall(wall, template, along, template.back_offset, sill, Kind.WALL_ITEM,
                                 self.layout.wall_indices[wall])
            if idx is not None:
                self.obstacles.add(self._front_zone(wall, template, along, template.back_offset, sill, 0.15))
                return idx
        return None

    def add_curtains(self, window_idx: int) -> None:
        win = self.layout.objects[window_idx]
        wall = win.wall
        edge = self.edges[wall]
        along = float((win.position[:2] - edge.start) @ edge.direction)
        ww = win.template.size[0]
        top = min(win.position[2] - self.shape.floor_top + win.template.size[2] + float(self.rng.uniform(0.08, 0.25)),
                  self.shape.wall_height - 0.05)
        bottom = float(self.rng.uniform(0.02, 0.1)) if self.rng.random() < 0.6 else \
            win.position[2] - self.shape.floor_top - float(self.rng.uniform(0.05, 0.2))
        for side in (-1, 1):
            if not self.room_left():
                return
            template = catalog.curtain(self.rng, top - bottom)
            a = along + side * (ww / 2 + template.size[0] / 2 + 0.02)
            if not template.size[0] / 2 < a < edge.length - template.size[0] / 2:
                continue
            self._try_wall(wall, template, a, template.back_offset, bottom, Kind.WALL_ITEM, self.layout.wall_indices[wall])

    def add_hanging(self, name: str) -> None:
        """A picture, mirror or clock on a free part of a wall, clear of furniture in front of it."""
        builder = catalog.HANGING_BUILDERS[name]
        for _ in range(self.cfg.placement_tries if self.room_left() else 0):
            template = builder(self.rng)
            wall = int(self.rng.integers(len(self.edges)))
            along = self._random_along(wall, template.size[0], 0.2)
            z = float(self.rng.uniform(1.1, 1.7))
            if along is None or z + template.size[2] > self.shape.wall_height - 0.1:
                continue
            if self._try_wall(wall, template, along, template.back_offset, z, Kind.WALL_ITEM,
                              self.layout.wall_indices[wall], keep_free_depth=0.3) is not None:
                return

    # -- furniture
    def add_against_wall(self, name: str, wall: int | None = None, along: float | None = None,
                         template: Template | None = None) -> int | None:
        """A piece of furniture with its back to a wall, facing into the room."""
        for _ in range(self.cfg.placement_tries if self.room_left() else 0):
            t = template or self.furniture(name)
            w = int(self.rng.integers(len(self.edges))) if wall is None else wall
            a = self._random_along(w, t.size[0], 0.02) if along is None else along
            if a is None:
                continue
            idx = self._try_wall(w, t, a, float(self.rng.uniform(0.01, 0.05)), 0.0, Kind.FURNITURE,
                                 self.layout.floor_index, check_floor=True)
            if idx is not None:
                return idx
            if along is not None:
                return None
        return None

    def add_free(self, template: Template, position_xy: np.ndarray, yaw: float, margin: float = CLEARANCE) -> int | None:
        if not self.room_left():
            return None
        pos = np.array([position_xy[0], position_xy[1], self.shape.floor_top])
        aabb = room_aabb(template, pos, yaw)
        if not self.shape.contains_rect(aabb[0], aabb[1], aabb[3], aabb[4], 0.05):
            return None
        if not self.obstacles.free(aabb, margin):
            return None
        return self._add(Placed(template, Kind.FURNITURE, pos, yaw, parent=self.layout.floor_index), aabb)

    def add_in_front(self, anchor: int, name: str, gap: tuple[float, float], facing: bool) -> int | None:
        """Furniture in front of ``anchor`` (a chair at a desk, a coffee table before a sofa)."""
        base = self.layout.objects[anchor]
        for _ in range(max(3, self.cfg.placement_tries // 5)):
            t = self.furniture(name)
            dist = base.template.size[1] / 2 + float(self.rng.uniform(*gap)) + t.size[1] / 2
            shift = float(self.rng.uniform(-0.15, 0.15)) * base.template.size[0]
            yaw = base.yaw + (math.pi if facing else 0.0)
            if self.off_axis():  # a chair pulled out askew, a coffee table at an angle
                turn = float(self.rng.uniform(0.15, 0.8)) * (1 if self.rng.random() < 0.5 else -1)
                yaw += turn
                dist += 0.5 * abs(math.sin(turn)) * max(t.size[0], t.size[1])
            center = _local_to_room(base, np.array([shift, dist, 0.0]))
            idx = self.add_free(t, center[:2], yaw)
            if idx is not None:
                return idx
        return None

    def add_free_standing(self, name: str) -> int | None:
        """A piece standing free on the floor (an armchair in the room, a plant, a bin), maybe turned."""
        for _ in range(self.cfg.placement_tries if self.room_left() else 0):
            t = self.furniture(name)
            yaw = float(self.rng.uniform(-math.pi, math.pi)) if self.off_axis() else HALF_PI * int(self.rng.integers(4))
            xy = np.array([self.rng.uniform(0, self.shape.width), self.rng.uniform(0, self.shape.depth)])
            idx = self.add_free(t, xy, yaw, margin=0.1)
            if idx is not None:
                return idx
        return None

    def add_table_group(self) -> None:
        """A dining table somewhere on the floor with chairs around it, all facing the table."""
        for _ in range(self.cfg.placement_tries if self.room_left() else 0):
            t = self.sized(catalog.table(self.rng))
            yaw = HALF_PI * int(self.rng.integers(2))
            if self.off_axis():
                yaw = float(self.rng.uniform(-math.pi / 2, math.pi / 2))
            x = float(self.rng.uniform(0, self.shape.width))
            y = float(self.rng.uniform(0, self.shape.depth))
            probe = room_aabb(t, np.array([x, y, 0.0]), yaw)
            if not self.shape.contains_rect(probe[0], probe[1], probe[3], probe[4], 0.55):
                continue
            table_idx = self.add_free(t, np.array([x, y]), yaw, margin=0.5)
            if table_idx is None:
                continue
            self._chairs_around(table_idx)
            return

    def _chairs_around(self, table_idx: int) -> None:
        table = self.layout.objects[table_idx]
        sx, sy, _ = table.template.size
        per_side = max(1, int(sx // 0.6))
        slots = []
        for side in (-1, 1):
            for k in range(per_side):
                along = (k + 0.5) / per_side * sx - sx / 2
                slots.append((np.array([along, side * sy / 2]), np.array([0.0, side]), table.yaw + (math.pi if side > 0 else 0.0)))
        if self.rng.random() < 0.4:
            for side in (-1, 1):
                slots.append((np.array([side * sx / 2, 0.0]), np.array([side, 0.0]), table.yaw + side * HALF_PI))
        self.rng.shuffle(slots)
        wanted = int(self.rng.integers(2, len(slots) + 1))
        for edge_point, outward, yaw in slots[:wanted]:
            if not self.room_left():
                return
            chair = self.sized(catalog.chair(self.rng))
            dist = float(self.rng.uniform(0.05, 0.25)) + chair.size[1] / 2
            local = np.array([edge_point[0] + outward[0] * dist, edge_point[1] + outward[1] * dist, 0.0])
            center = _local_to_room(table, local)
            if self.off_axis():
                yaw += float(self.rng.uniform(-0.5, 0.5))
            self.add_free(chair, center[:2], yaw)

    def add_beside(self, anchor: int, name: str) -> None:
        """Furniture next to ``anchor`` along the same wall (nightstands beside a bed)."""
        base = self.layout.objects[anchor]
        wall = self._wall_of(base)
        if wall is None:
            return
        edge = self.edges[wall]
        along = float((base.position[:2] - edge.start) @ edge.direction)
        for side in (-1, 1):
            if not self.room_left():
                return
            t = self.furniture(name)
            a = along + side * (base.template.size[0] / 2 + float(self.rng.uniform(0.04, 0.1)) + t.size[0] / 2)
            self.add_against_wall(name, wall=wall, along=a, template=t)

    def _wall_of(self, p: Placed) -> int | None:
        for i, edge in enumerate(self.edges):
            if abs(math.remainder(edge.yaw - p.yaw, 2 * math.pi)) < 1e-6:
                rel = p.position[:2] - edge.start
                offset, along = float(rel @ edge.inward), float(rel @ edge.direction)
                if 0 <= offset < p.template.size[1] / 2 + 0.06 and 0 <= along <= edge.length:
                    return i
        return None

    # -- clutter (not in the graph, not counted in the budget)
    def add_clutter(self, count: int) -> None:
        """Unlabelled things on the floor and on furniture tops and shelves, clear of everything else."""
        surfaces = [(i, s) for i, p in enumerate(self.layout.objects) if p.kind == Kind.FURNITURE
                    for s in p.template.surfaces]
        for _ in range(count):
            for _ in range(max(3, self.cfg.placement_tries // 5)):
                if surfaces and self.rng.random() < 0.4:
                    parent, surface = surfaces[int(self.rng.integers(len(surfaces)))]
                    placed = self._clutter_on(parent, surface)
                else:
                    placed = self._clutter_on_floor()
                if placed:
                    break

    def _clutter_on_floor(self) -> bool:
        t = clutter.floor_item(self.rng)
        yaw = float(self.rng.uniform(-math.pi, math.pi))
        pos = np.array([self.rng.uniform(0, self.shape.width), self.rng.uniform(0, self.shape.depth), self.shape.floor_top])
        aabb = room_aabb(t, pos, yaw)
        if not self.shape.contains_rect(aabb[0], aabb[1], aabb[3], aabb[4], 0.02) or not self.obstacles.free(aabb, 0.02):
            return False
        self._add_clutter(Placed(t, Kind.FURNITURE, pos, yaw, parent=self.layout.floor_index), aabb)
        return True

    def _clutter_on(self, parent: int, surface: Surface) -> bool:
        t = clutter.surface_item(self.rng)
        turn = float(self.rng.uniform(-math.pi, math.pi))
        extent = room_aabb(t, np.zeros(3), turn)  # footprint in the parent's frame
        ex, ey, sz = extent[3] - extent[0], extent[4] - extent[1], extent[5] - extent[2]
        if ex > surface.x1 - surface.x0 or ey > surface.y1 - surface.y0 or sz > surface.clearance:
            return False
        x = float(self.rng.uniform(surface.x0 + ex / 2, surface.x1 - ex / 2))
        y = float(self.rng.uniform(surface.y0 + ey / 2, surface.y1 - ey / 2))
        base = self.layout.objects[parent]
        pos = _local_to_room(base, np.array([x, y, surface.z]))
        aabb = room_aabb(t, pos, base.yaw + turn)
        if not self.obstacles.free(aabb, 0.0, ignore=parent):
            return False
        self._add_clutter(Placed(t, Kind.SMALL, pos, base.yaw + turn, parent=parent), aabb)
        return True

    def _add_clutter(self, placed: Placed, aabb: np.ndarray) -> None:
        self.layout.clutter.append(placed)
        self.obstacles.add(aabb, CLUTTER_OWNER)

    # -- small objects
    def add_small_objects(self) -> None:
        """Fill the budget with small objects on the furniture's surfaces, round-robin."""
        slots = [(i, s) for i, p in enumerate(self.layout.objects) if p.kind == Kind.FURNITURE
                 for s in p.template.surfaces]
        if not slots:
            return
        used: dict[int, list[np.ndarray]] = {}
        failures = 0
        while self.room_left() and failures < 4 * len(slots) + 8:
            k = int(self.rng.integers(len(slots)))
            if not self._try_small(slots[k][0], slots[k][1], used.setdefault(k, [])):
                failures += 1

    def _try_small(self, parent: int, surface: Surface, used: list[np.ndarray]) -> bool:
        if not self.room_left():
            return False
        name = surface.accepts[int(self.rng.integers(len(surface.accepts)))]
        t = self.sized(catalog.SMALL_BUILDERS[name](self.rng))
        sx, sy, sz = t.size
        if sx > surface.x1 - surface.x0 or sy > surface.y1 - surface.y0 or sz > surface.clearance:
            return False
        x = float(self.rng.uniform(surface.x0 + sx / 2, surface.x1 - sx / 2))
        y = float(self.rng.uniform(surface.y0 + sy / 2, surface.y1 - sy / 2))
        rect = np.array([x - sx / 2, y - sy / 2, x + sx / 2, y + sy / 2])
        for other in used:
            if rect[0] < other[2] + 0.01 and other[0] < rect[2] + 0.01 and rect[1] < other[3] + 0.01 and other[1] < rect[3] + 0.01:
                return False
        base = self.layout.objects[parent]
        pos = _local_to_room(base, np.array([x, y, surface.z]))
        aabb = room_aabb(t, pos, base.yaw)
        if not self.obstacles.free(aabb, 0.0, ignore=parent):  # e.g. a lamp shade under a picture
            return False
        used.append(rect)
        self._add(Placed(t, Kind.SMALL, pos, base.yaw, parent=parent), aabb)
        return True


ROOM_TYPES: tuple[str, ...] = ("bedroom", "living room", "office", "dining room")
FURNITURE_RESERVE = 3  # budget kept free of windows and curtains, for furniture
MIN_FURNITURE = 3
FILLERS: tuple[str, ...] = ("cabinet", "bookshelf", "floor_plant", "trash_can", "armchair", "floor_lamp")
FREE_STANDING: tuple[str, ...] = ("armchair", "floor_plant", "stool", "trash_can", "floor_lamp", "chair")


def _furnish_bedroom(f: _Furnisher) -> None:
    bed = f.add_against_wall("bed")
    if bed is not None and f.rng.random() < 0.8:
        f.add_beside(bed, "nightstand")
    for name, p in (("wardrobe", 0.8), ("desk", 0.4), ("bookshelf", 0.4), ("floor_plant", 0.4), ("trash_can", 0.3),
                    ("floor_lamp", 0.2), ("cabinet", 0.2)):
        if f.rng.random() < p and f.room_left(2):
            idx = f.add_against_wall(name)
            if name == "desk" and idx is not None and f.room_left():
                f.add_in_front(idx, "chair", (0.02, 0.25), facing=True)


def _furnish_living(f: _Furnisher) -> None:
    sofa = f.add_against_wall("sofa")
    if sofa is not None and f.rng.random() < 0.9 and f.room_left():
        f.add_in_front(sofa, "coffee_table", (0.3, 0.5), facing=False)
    for name, p in (("tv_stand", 0.8), ("armchair", 0.6), ("bookshelf", 0.5), ("floor_plant", 0.6), ("floor_lamp", 0.5),
                    ("armchair", 0.3), ("cabinet", 0.3)):
        if f.rng.random() < p and f.room_left(2):
            f.add_against_wall(name)


def _furnish_office(f: _Furnisher) -> None:
    for _ in range(int(f.rng.integers(1, 4))):
        if not f.room_left(3):
            break
        desk = f.add_against_wall("desk")
        if desk is not None:
            f.add_in_front(desk, "chair", (0.02, 0.25), facing=True)
    for name, p in (("bookshelf", 0.7), ("bookshelf", 0.3), ("cabinet", 0.5), ("trash_can", 0.6), ("floor_plant", 0.5),
                    ("armchair", 0.2)):
        if f.rng.random() < p and f.room_left(2):
            f.add_against_wall(name)


def _furnish_dining(f: _Furnisher) -> None:
    f.add_table_group()
    for name, p in (("cabinet", 0.7), ("cabinet", 0.3), ("bookshelf", 0.3), ("floor_plant", 0.5), ("floor_lamp", 0.2),
                    ("stool", 0.1)):
        if f.rng.random() < p and f.room_left(2):
            f.add_against_wall(name)


_FURNISH = {"bedroom": _furnish_bedroom, "living room": _furnish_living, "office": _furnish_office,
            "dining room": _furnish_dining}


def furnish_room(rng: np.random.Generator, cfg: SynthConfig, shape: RoomShape) -> RoomLayout:
    """Walls, openings, furniture of a random room type, decorations, then small objects."""
    f = _Furnisher(rng, cfg, shape)
    f.add_structure()
    f.set_budget()
    f.add_door()
    if rng.random() < 0.15:
        f.add_door()
    for _ in range(int(rng.integers(0, 3))):
        if not f.room_left(1 + FURNITURE_RESERVE):
            break
        win = f.add_window()
        if win is not None and rng.random() < 0.4 and f.room_left(2 + FURNITURE_RESERVE):
            f.add_curtains(win)
    _FURNISH[ROOM_TYPES[int(rng.integers(len(ROOM_TYPES)))]](f)
    if cfg.free_standing_range[1] > 0:
        for _ in range(int(rng.integers(cfg.free_standing_range[0], cfg.free_standing_range[1] + 1))):
            if f.room_left(2):
                f.add_free_standing(FREE_STANDING[int(rng.integers(len(FREE_STANDING)))])
    for _ in range(6):  # a room program can fail in a cramped room: top up with simple pieces
        if f.furniture_count() >= MIN_FURNITURE or not f.room_left(2):
            break
        f.add_against_wall(FILLERS[int(rng.integers(len(FILLERS)))])
    for _ in range(int(rng.integers(0, 3))):
        if f.room_left(2):
            f.add_hanging(("picture", "picture", "mirror", "clock")[int(rng.integers(4))])
    f.add_small_objects()
    while f.count < cfg.min_objects and f.room_left():
        before = f.count
        f.add_against_wall(("floor_plant", "trash_can", "cabinet")[int(rng.integers(3))])
        f.add_small_objects()
        if f.count == before:
            break
    if cfg.clutter_count_range[1] > 0:
        f.add_clutter(int(rng.integers(cfg.clutter_count_range[0], cfg.clutter_count_range[1] + 1)))
    return f.layout
