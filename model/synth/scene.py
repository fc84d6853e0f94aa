"""One synthetic scene from one seed: room, furniture, ground-truth graph, scan and splats.

The pipeline is: draw the room shape and yaw -> furnish it in the room frame (:mod:`layout`)
-> rotate into the world frame (:mod:`world`) -> canonical order (:mod:`ordering`) ->
relationships by geometric rules (:mod:`relations`) -> sample both modalities from the same
parts (:mod:`pointcloud`, :mod:`splats`). Everything draws from one ``numpy`` generator
seeded with the scene seed, so a seed and a config fully determine the scene.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime

import numpy as np

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.schemas.graph import ModelInfo, Relationship, SceneGraph, SceneObject

from .colors import palette_family
from .config import V2_ROOM_TYPES, SynthConfig
from .layout import furnish_room
from .ordering import canonical_order
from .pointcloud import make_point_cloud, scan_density
from .relations import scene_relationships
from .room import draw_shape
from .scan_artifacts import apply_artifacts, random_artifacts, scene_observed_graph
from .splats import make_gaussians
from .splits import scene_name, scene_seed
from .surface import part_arrays, sample_surfaces
from .world import WorldObject, clutter_to_world, room_frame, to_world, world_edges

# 2: floaters hang near surfaces instead of filling the world-axis box. 3: v3 content (SynthConfig's
# v3 fields, GENERATOR_PRESETS["v3"]). 4: boxes in the observed convention (schemas/box_convention.py);
# a scene records SynthConfig.generator_version, "2" by default
GENERATOR_VERSION = "2"
GENERATOR_VERSIONS = ("2", "3", "4")
ARTIFACT_STREAM = 3  # scan imperfections draw from their own stream, so the clean scene stays the same
_EPOCH = datetime(2026, 1, 1, tzinfo=UTC)  # fixed so graphs are byte-identical per seed


@dataclass
class SyntheticScene:
    """A generated scene. ``objects`` and the per-sample ids index ``graph.objects`` (ids 0..n-1)."""

    name: str
    seed: int
    graph: SceneGraph
    point_cloud: PointCloud | None  # None only when the config turns it off
    gaussians: GaussianSplat | None
    objects: list[WorldObject]  # same order as graph.objects; built part boxes (before any scan artifact offset)
    point_object_ids: np.ndarray  # [N] int32, object id of each point
    splat_object_ids: np.ndarray  # [M] int32, object id of each splat, -1 for floaters and clutter
    clutter: list[WorldObject] = field(default_factory=list)  # sampled (object id -1), not in the graph
    room_type: str = ""


def _round(v: float) -> float:
    return round(float(v), 4)


def _scene_object(i: int, obj: WorldObject) -> SceneObject:
    b = obj.box
    return SceneObject(id=i, label=obj.label, center=tuple(_round(v) for v in b.center),
                       size=tuple(max(_round(v), 1e-4) for v in b.size), yaw=b.yaw)


def generate_scene(seed: int, config: SynthConfig | None = None) -> SyntheticScene:
    """The scene of ``seed`` (see :func:`splits.scene_seed`); deterministic per (seed, config)."""
    cfg = config or SynthConfig()
    name = scene_name(seed)  # validates the seed (>= 0)
    with palette_family(cfg.style_family):
        return _generate(seed, name, cfg)


def _generate(seed: int, name: str, cfg: SynthConfig) -> SyntheticScene:
    rng = np.random.default_rng(seed)
    room_yaw = float(rng.uniform(-math.pi, math.pi)) if rng.random() < cfg.rotate_probability else 0.0
    # v2 drew the room type after the shape; other type lists draw it first, since it sets the shape
    room_type = None if cfg.room_types == V2_ROOM_TYPES else cfg.room_types[int(rng.integers(len(cfg.room_types)))]
    shape = draw_shape(rng, cfg, room_yaw, room_type)
    layout = furnish_room(rng, cfg, shape, room_type)
    frame = room_frame(layout, room_yaw, cfg.wall_thickness, float(rng.uniform(*cfg.room_margin_range)))
    objects = to_world(layout, frame)
    edges = world_edges(shape.edges(), frame)
    order = canonical_order(objects, edges)
    new_id = {old: new for new, old in enumerate(order)}
    objects = [replace(objects[old], parent=None if objects[old].parent is None else new_id[objects[old].parent])
               for old in order]
    relations = scene_relationships(objects, cfg)
    clutter = clutter_to_world(layout, frame)
    parts = part_arrays(objects + clutter)
    parts.object_id[parts.object_id >= len(objects)] = -1  # clutter: sampled, never labelled
    brightness = float(rng.uniform(0.85, 1.1))
    cloud_per_m2 = scan_density(parts, cfg.points_per_m2, cfg.min_points, cfg.max_points,
                                1.0 - cfg.density_variation / 2) if cfg.make_point_cloud else 0.0
    splat_cap = int(cfg.max_splats / (1.0 + cfg.floater_fraction))
    splat_per_m2 = scan_density(parts, cfg.splats_per_m2, cfg.min_splats, max(splat_cap, cfg.min_splats),
                                1.0) if cfg.make_gaussians else 0.0
    # one sampling pass for both modalities, then a random split: distinct samples, one occlusion test
    samples = sample_surfaces(parts, cloud_per_m2 + splat_per_m2, rng, cfg.contact_margin_m)
    to_cloud = rng.random(len(samples)) < cloud_per_m2 / (cloud_per_m2 + splat_per_m2)
    cloud, point_ids = make_point_cloud(samples.subset(np.nonzero(to_cloud)[0]), cfg, rng, brightness) \
        if cfg.make_point_cloud else (None, np.zeros(0, np.int32))
    splats, splat_ids = make_gaussians(samples.subset(np.nonzero(~to_cloud)[0]), splat_per_m2, cfg, rng, brightness) \
        if cfg.make_gaussians else (None, np.zeros(0, np.int32))
    graph = SceneGraph(
        id=name, created_at=_EPOCH, model=ModelInfo(name="synth", version=cfg.generator_version),
        objects=[_scene_object(i, o) for i, o in enumerate(objects)],
        relationships=[Relationship(subject=e.subject, predicate=e.predicate, object=e.object) for e in relations],
    )
    scene = SyntheticScene(name, seed, graph, cloud, splats, objects, point_ids.astype(np.int32),
                           splat_ids.astype(np.int32), clutter, layout.room_type)
    observed = cfg.box_convention == "observed"
    if cfg.scan_artifact_strength > 0:
        artifact_rng = np.random.default_rng([seed, ARTIFACT_STREAM])
        artifacts = random_artifacts(artifact_rng, cfg.scan_artifact_strength, cfg.corridor_scan_share)
        scene = apply_artifacts(scene, artifacts, artifact_rng, observed_boxes=observed,
                                shared_openings=cfg.shared_door_openings)
    elif observed:
        scene = replace(scene, graph=scene_observed_graph(scene))
    return scene


def stream_scenes(split: str, start: int = 0, config: SynthConfig | None = None) -> Iterator[SyntheticScene]:
    """Scenes ``start``, ``start + 1``, ... of ``split``, without end (the training stream)."""
    index = start
    while True:
        yield generate_scene(scene_seed(split, index), config)
        index += 1


__all__ = ["SyntheticScene", "generate_scene", "stream_scenes"]
