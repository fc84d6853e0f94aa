"""Multi-room apartments: v3 rooms on both sides of a corridor, joined by door openings.

Why: the writer decodes one room-sized window, so scans of whole floors need a partition and a
merge (``model/tiling``); testing those needs floors with a known room layout. Each room is an
ordinary generated room (axis-aligned, rectangular, so its floor box is its outline), shifted so
its corridor-side wall lines the corridor; an opening is cut through that wall (points and
splats removed up to door height, the wall above stays as a lintel). The corridor gets a floor
and closing walls where no room lines it. Ground truth: every room's objects in the apartment
frame (ids renumbered), their relationships, and a ``rooms`` layer with outlines and contents.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from graphwrit3r.model.io.clean import take_rows
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.schemas.graph import Relationship, Room, SceneGraph, SceneObject

from .config import SynthConfig, SynthConfigError
from .scene import SyntheticScene, generate_scene
from .splits import scene_name

MIN_ROOMS, MAX_ROOMS = 2, 8
DOOR_WIDTH_M = 0.9
DOOR_HEIGHT_M = 2.05
CORRIDOR_WIDTH_RANGE = (1.3, 1.8)
CORRIDOR_WALL_HEIGHT = 2.5
MARGIN_M = 0.5  # the apartment's outer walls start this far from the origin


@dataclass
class SyntheticApartment:
    """A generated floor. ``graph.rooms`` is the ground-truth partition; ids index ``graph.objects``."""

    name: str
    seed: int
    graph: SceneGraph
    point_cloud: PointCloud | None
    gaussians: GaussianSplat | None
    rooms: list[SyntheticScene]  # the source rooms, untouched (room frame), in graph.rooms order
    offsets: list[np.ndarray]  # [2] shift of each source room into the apartment frame
    point_room_ids: np.ndarray  # [N] index into graph.rooms of each point (the corridor's points included)

    @property
    def area_m2(self) -> float:
        return float(sum(_polygon_area(np.asarray(r.polygon)) for r in self.graph.rooms))


def apartment_config(base: SynthConfig | None = None) -> SynthConfig:
    """The per-room config: v3 content, axis-aligned rectangular rooms (so the floor box is the outline)."""
    return replace(base or SynthConfig.preset("v3"), rotate_probability=0.0, l_shape_probability=0.0)


def generate_apartment(seed: int, rooms: int | None = None, config: SynthConfig | None = None) -> SyntheticApartment:
    """The apartment of ``seed`` with ``rooms`` rooms (2..8; drawn when None), deterministic per arguments."""
    rng = np.random.default_rng([seed, 30])
    count = int(rng.integers(MIN_ROOMS, MAX_ROOMS + 1)) if rooms is None else rooms
    if not MIN_ROOMS <= count <= MAX_ROOMS:
        raise SynthConfigError(f"an apartment has {MIN_ROOMS}..{MAX_ROOMS} rooms, not {count}")
    cfg = apartment_config(config)
    room_seeds = [int(s) for s in rng.integers(0, 2**40, count)]
    scenes = [generate_scene(s, cfg) for s in room_seeds]
    corridor_w = float(rng.uniform(*CORRIDOR_WIDTH_RANGE))
    t = cfg.wall_thickness
    bottom, top = scenes[: (count + 1) // 2], scenes[(count + 1) // 2:]
    offsets: list[np.ndarray] = []
    sides: list[str] = []
    rows_end = []
    for row, side in ((bottom, "bottom"), (top, "top")):
        x = MARGIN_M
        for scene in row:
            x0, y0, x1, y1 = _floor_rect(scene)
            dx = x + t - x0
            dy = -(y1 + t) if side == "bottom" else corridor_w - (y0 - t)
            offsets.append(np.array([dx, dy]))
            sides.append(side)
            x += (x1 - x0) + 2 * t
        rows_end.append(x)
    corridor = (MARGIN_M + t, 0.0, max(rows_end) - t, corridor_w)
    # the rooms sit just below / above the corridor; shift the whole floor so it starts near the origin
    low_y = min(_floor_rect(s)[1] + o[1] - t for s, o in zip(scenes, offsets, strict=True))
    shift = np.array([0.0, MARGIN_M - low_y])
    offsets = [o + shift for o in offsets]
    corridor = (corridor[0], corridor[1] + shift[1], corridor[2], corridor[3] + shift[1])
    return _assemble(seed, scenes, offsets, sides, corridor, rows_end, cfg, rng)


def _floor_rect(scene: SyntheticScene) -> tuple[float, float, float, float]:
    floor = next(o for o in scene.graph.objects if o.label == "floor")
    (cx, cy, _), (sx, sy, _) = floor.center, floor.size
    if abs(abs(floor.yaw) % np.pi - np.pi / 2) < 0.1:  # a quarter-symmetric box may be turned by 90 degrees
        sx, sy = sy, sx
    return cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2


def _polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _rect_polygon(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(round(x0, 4), round(y0, 4)), (round(x1, 4), round(y0, 4)), (round(x1, 4), round(y1, 4)), (round(x0, 4), round(y1, 4))]


def _door_span(scene: SyntheticScene, offset: np.ndarray, side: str, rng: np.random.Generator) -> tuple[float, float]:
    """x range of the opening in the corridor-side wall, clear of wall items on that wall when possible."""
    x0, _, x1, _ = (v + offset[i % 2] for i, v in enumerate(_floor_rect(scene)))
    lo, hi = x0 + 0.2, x1 - 0.2 - DOOR_WIDTH_M
    if hi <= lo:
        return x0, x1
    y_wall = (_floor_rect(scene)[3] if side == "bottom" else _floor_rect(scene)[1]) + offset[1]
    blockers = []
    for obj in scene.graph.objects:
        if obj.label in ("wall", "floor", "ceiling"):
            continue
        cx, cy = obj.center[0] + offset[0], obj.center[1] + offset[1]
        reach = max(obj.size[0], obj.size[1]) / 2
        if abs(cy - y_wall) < reach + 0.5:
            blockers.append((cx - reach, cx + reach))
    start = lo
    for _ in range(20):
        start = float(rng.uniform(lo, hi))
        if all(start + DOOR_WIDTH_M < b0 or start > b1 for b0, b1 in blockers):
            break
    return start, start + DOOR_WIDTH_M


def _corridor_samples(corridor, rows_end, cfg: SynthConfig, floor_top: float, rng: np.random.Generator):
    """Points on the corridor's floor and on the walls that close it where no room lines it."""
    x0, y0, x1, y1 = corridor
    t = cfg.wall_thickness
    per_m2 = cfg.points_per_m2
    walls = [(x0 - t / 2, y0, x0 - t / 2, y1), (x1 + t / 2, y0, x1 + t / 2, y1)]
    bottom_end, top_end = rows_end
    if bottom_end < x1:
        walls.append((bottom_end, y0 - t / 2, x1, y0 - t / 2))
    if top_end < x1:
        walls.append((top_end, y1 + t / 2, x1, y1 + t / 2))
    xyz_parts = []
    n = max(int((x1 - x0) * (y1 - y0) * per_m2), 1)
    xyz_parts.append(np.c_[rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), np.full(n, floor_top)])
    for ax, ay, bx, by in walls:
        length = float(np.hypot(bx - ax, by - ay))
        m = max(int(length * CORRIDOR_WALL_HEIGHT * per_m2), 1)
        s = rng.random(m)
        xyz_parts.append(np.c_[ax + s * (bx - ax), ay + s * (by - ay), floor_top + rng.random(m) * CORRIDOR_WALL_HEIGHT])
    xyz = np.concatenate(xyz_parts) + rng.normal(0, cfg.depth_noise_m, (sum(len(p) for p in xyz_parts), 3))
    objects = [SceneObject(id=0, label="floor", center=((x0 + x1) / 2, (y0 + y1) / 2, floor_top / 2),
                           size=(x1 - x0, y1 - y0, max(floor_top, 1e-3)), yaw=0.0)]
    for ax, ay, bx, by in walls:
        along_x = abs(bx - ax) > abs(by - ay)
        length = float(np.hypot(bx - ax, by - ay)) + (0 if along_x else t)
        objects.append(SceneObject(id=0, label="wall", center=((ax + bx) / 2, (ay + by) / 2, (floor_top + CORRIDOR_WALL_HEIGHT) / 2),
                                   size=(length, t, CORRIDOR_WALL_HEIGHT + floor_top), yaw=0.0 if along_x else np.pi / 2))
    return xyz.astype(np.float32), objects


def _assemble(seed, scenes, offsets, sides, corridor, rows_end, cfg: SynthConfig, rng) -> SyntheticApartment:
    t = cfg.wall_thickness
    objects: list[SceneObject] = []
    relationships: list[Relationship] = []
    rooms: list[Room] = []
    clouds, cloud_rooms, splat_parts = [], [], []
    for k, (scene, offset, side) in enumerate(zip(scenes, offsets, sides, strict=True)):
        base = len(objects)
        shift3 = np.array([offset[0], offset[1], 0.0], np.float32)
        for obj in scene.graph.objects:
            c = obj.center
            objects.append(obj.model_copy(update={"id": base + obj.id, "center": (round(c[0] + offset[0], 4), round(c[1] + offset[1], 4), c[2])}))
        relationships += [r.model_copy(update={"subject": r.subject + base, "object": r.object + base}) for r in scene.graph.relationships]
        x0, y0, x1, y1 = _floor_rect(scene)
        rooms.append(Room(id=k, label=scene.room_type or "room", polygon=_rect_polygon(x0 + offset[0], y0 + offset[1], x1 + offset[0], y1 + offset[1]),
                          objects=list(range(base, len(objects)))))
        door = _door_span(scene, offset, side, rng)
        wall_y = (y1 + offset[1], y1 + offset[1] + t) if side == "bottom" else (y0 + offset[1] - t, y0 + offset[1])
        floor_top = cfg.floor_thickness
        if scene.point_cloud is not None:
            xyz = scene.point_cloud.xyz + shift3
            keep = ~_in_opening(xyz, door, wall_y, floor_top)
            clouds.append(take_rows(replace(scene.point_cloud, xyz=xyz), keep))
            cloud_rooms.append(np.full(int(keep.sum()), k, np.int32))
        if scene.gaussians is not None:
            g = scene.gaussians
            xyz = g.xyz + shift3
            keep = ~_in_opening(xyz, door, wall_y, floor_top)
            splat_parts.append(take_rows(replace(g, xyz=xyz, report=None), keep))
    corridor_xyz, corridor_objects = _corridor_samples(corridor, rows_end, cfg, cfg.floor_thickness, rng)
    base = len(objects)
    objects += [o.model_copy(update={"id": base + i}) for i, o in enumerate(corridor_objects)]
    rooms.append(Room(id=len(scenes), label="corridor", polygon=_rect_polygon(*corridor), objects=list(range(base, len(objects)))))
    point_cloud = gaussians = None
    if clouds:
        grey = np.clip(0.55 + rng.normal(0, 0.03, (len(corridor_xyz), 3)), 0, 1).astype(np.float32)
        normals = None
        if all(c.normals is not None for c in clouds):
            normals = np.concatenate([c.normals for c in clouds] + [np.tile(np.array([[0, 0, 1]], np.float32), (len(corridor_xyz), 1))])
        point_cloud = PointCloud(xyz=np.concatenate([c.xyz for c in clouds] + [corridor_xyz]),
                                 rgb=np.concatenate([c.rgb for c in clouds] + [grey]), normals=normals)
        cloud_rooms.append(np.full(len(corridor_xyz), len(scenes), np.int32))
    if splat_parts:
        n = len(corridor_xyz)
        corridor_splats = GaussianSplat(
            xyz=corridor_xyz + rng.normal(0, 0.003, (n, 3)).astype(np.float32),
            rgb=np.clip(0.55 + rng.normal(0, 0.03, (n, 3)), 0, 1).astype(np.float32),
            opacity=np.full(n, 0.8, np.float32), scale=np.full((n, 3), 0.01, np.float32),
            quat=np.tile(np.array([1, 0, 0, 0], np.float32), (n, 1)))
        parts = splat_parts + [corridor_splats]
        gaussians = GaussianSplat(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("xyz", "rgb", "opacity", "scale", "quat")))
    name = f"apartment-{scene_name(seed).removeprefix('synth-')}"
    graph = SceneGraph(id=name, created_at=scenes[0].graph.created_at, model=scenes[0].graph.model,
                       objects=objects, relationships=relationships, rooms=rooms)
    point_room_ids = np.concatenate(cloud_rooms) if cloud_rooms else np.zeros(0, np.int32)
    return SyntheticApartment(name, seed, graph, point_cloud, gaussians, scenes, offsets, point_room_ids)


def _in_opening(xyz: np.ndarray, door: tuple[float, float], wall_y: tuple[float, float], floor_top: float) -> np.ndarray:
    """Samples inside the door opening's slab (the wall and whatever stands in its thickness)."""
    return ((xyz[:, 0] >= door[0]) & (xyz[:, 0] <= door[1]) & (xyz[:, 1] >= wall_y[0] - 0.03)
            & (xyz[:, 1] <= wall_y[1] + 0.03) & (xyz[:, 2] > floor_top + 0.02) & (xyz[:, 2] < floor_top + DOOR_HEIGHT_M))


__all__ = ["SyntheticApartment", "apartment_config", "generate_apartment"]
