"""Scans that are not rooms: one piece of furniture alone, outdoor ground with bushes, a paved yard.

Why: a model trained on rooms invents a room around whatever it is shown. Grounding has to
recognise these scans from their geometry and drop what the model invented; these generators
give it scans whose truth is known (the one real object, or nothing) to be measured and tested on.
Every scan is a ``PointCloud`` in metres, z up, drawn from one seed.
"""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.schemas.graph import SceneGraph, SceneObject

from .config import SynthConfig
from .scene import generate_scene
from .splits import scene_seed

ROOM_SHELL = frozenset({"floor", "wall", "ceiling", "door", "window"})
NON_ROOM_KINDS = ("object", "object_on_floor", "outdoor", "yard")


def single_object(index: int, with_floor: bool = False, config: SynthConfig | None = None) -> tuple[PointCloud, SceneGraph]:
    """The points of one piece of furniture of test room ``index`` (seed 100 + index), alone.

    The pieces cycle through the room's largest three, so a run sees beds and sofas as well as
    tables and chairs. ``with_floor`` keeps the floor within 0.5 m of the piece's footprint: a
    capture of one object standing on the ground. The ground truth holds the piece (and the floor patch, a box round its samples).
    """
    scene = generate_scene(scene_seed("test", 100 + index), config or SynthConfig.preset("v3", make_gaussians=False))
    candidates = sorted(
        (o for o in scene.graph.objects if o.label not in ROOM_SHELL), key=lambda o: -o.size[0] * o.size[1] * o.size[2]
    )
    target = candidates[index % min(3, len(candidates))]
    cloud = scene.point_cloud
    keep = scene.point_object_ids == target.id
    truth = [target]
    if with_floor:
        floor = next(o for o in scene.graph.objects if o.label == "floor")
        near = np.all(np.abs(cloud.xyz[:, :2] - np.asarray(target.center[:2])) <= np.max(target.size[:2]) / 2 + 0.5, axis=1)
        patch = (scene.point_object_ids == floor.id) & near
        lo, hi = cloud.xyz[patch].min(axis=0), cloud.xyz[patch].max(axis=0)
        truth.append(floor.model_copy(update={"center": tuple(map(float, (lo + hi) / 2)), "size": tuple(map(float, np.maximum(hi - lo, floor.size[2]))), "yaw": 0.0}))
        keep |= patch
    return PointCloud(xyz=cloud.xyz[keep], rgb=cloud.rgb[keep]), SceneGraph(id=f"object-{index}", objects=truth)


def outdoor_blob(seed: int) -> PointCloud:
    """Uneven ground (10 m x 10 m) with bushes: no floor plane, no walls."""
    rng = np.random.default_rng(seed)
    n = 40_000
    xy = rng.random((n, 2)) * 10.0
    z = 0.25 * np.sin(xy[:, 0] * 0.9) * np.cos(xy[:, 1] * 0.7) + 0.1 * rng.standard_normal(n) + 0.03 * xy[:, 0]
    parts = [np.c_[xy, z]]
    for _ in range(int(rng.integers(3, 7))):
        centre = np.r_[rng.random(2) * 10.0, rng.uniform(0.3, 1.2)]
        parts.append(_ellipsoid(rng, centre, rng.uniform(0.4, 1.2, 3), 3000))
    return _cloud(rng, parts, (0.3, 0.5, 0.2))


def paved_yard(seed: int) -> tuple[PointCloud, SceneGraph]:
    """Flat paving (12 m x 12 m, a floor plane) with trees and a parked car: no walls, no ceiling.

    The ground truth holds the paving as a floor (the one surface a room graph may name there).
    """
    rng = np.random.default_rng(seed)
    n = 50_000
    xy = rng.random((n, 2)) * 12.0
    parts = [np.c_[xy, 0.005 * rng.standard_normal(n)]]
    for _ in range(int(rng.integers(2, 5))):
        base = rng.random(2) * 12.0
        height = rng.uniform(1.8, 3.0)
        angle = rng.random(600) * 2 * np.pi
        trunk = np.c_[base + 0.12 * np.c_[np.cos(angle), np.sin(angle)], rng.random(600) * height]
        crown = _ellipsoid(rng, np.r_[base, height + 0.8], np.r_[rng.uniform(1.0, 1.6, 2), rng.uniform(0.8, 1.2)], 4000)
        parts += [trunk, crown]
    car = rng.random(2) * 8.0 + 2.0
    parts.append(_box_shell(rng, np.r_[car, 0.75], np.array([4.2, 1.8, 1.4]), 5000))
    paving = SceneObject(id=0, label="floor", center=(6.0, 6.0, 0.0), size=(12.0, 12.0, 0.05), yaw=0.0)
    return _cloud(rng, parts, (0.45, 0.45, 0.42)), SceneGraph(id=f"yard-{seed}", objects=[paving])


def _ellipsoid(rng: np.random.Generator, centre: np.ndarray, radius: np.ndarray, n: int) -> np.ndarray:
    direction = rng.standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return centre + direction * radius * rng.uniform(0.7, 1.0, (n, 1))


def _box_shell(rng: np.random.Generator, centre: np.ndarray, size: np.ndarray, n: int) -> np.ndarray:
    """Samples on the sides and top of an axis-aligned box (its underside is not seen)."""
    u = rng.random((n, 3)) - 0.5
    face = rng.integers(0, 5, n)  # 0..3 the sides, 4 the top
    axis = np.where(face < 2, 0, np.where(face < 4, 1, 2))
    u[np.arange(n), axis] = np.where(face % 2 == 0, 0.5, -0.5)
    u[face == 4, 2] = 0.5
    return centre + u * size


def _cloud(rng: np.random.Generator, parts: list[np.ndarray], colour: tuple[float, float, float]) -> PointCloud:
    xyz = np.concatenate(parts).astype(np.float32)
    xyz[:, 2] -= xyz[:, 2].min()
    rgb = np.clip(np.asarray(colour) + 0.15 * rng.standard_normal((len(xyz), 3)), 0, 1).astype(np.float32)
    return PointCloud(xyz=xyz, rgb=rgb)
