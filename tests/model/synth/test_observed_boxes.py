"""Generator v4: ground-truth boxes in the observed convention (schemas/box_convention.py)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.model.synth.observed_boxes import observed_graph
from graphwrit3r.schemas.box_convention import MIN_BOX_EXTENT_M, MIN_OBSERVED_SAMPLES

LIGHT = {"points_per_m2": 100, "min_points": 4000, "max_points": 12000,
         "splats_per_m2": 100, "min_splats": 4000, "max_splats": 12000}


@cache
def _pair(index: int, artifacts: float):
    built = generate_scene(scene_seed("test", index), SynthConfig.preset("v3", scan_artifact_strength=artifacts, **LIGHT))
    seen = generate_scene(scene_seed("test", index), SynthConfig.preset("v4", scan_artifact_strength=artifacts, **LIGHT))
    return built, seen


def _samples(scene):
    return [(m.xyz, ids) for m, ids in ((scene.point_cloud, scene.point_object_ids),
                                        (scene.gaussians, scene.splat_object_ids)) if m is not None]


def test_v4_is_v3_with_measured_boxes_and_recorded_as_version_4():
    built, seen = _pair(0, 0.0)
    assert seen.graph.model.version == "4" and built.graph.model.version == "3"
    assert np.array_equal(built.point_cloud.xyz, seen.point_cloud.xyz)  # same scan
    assert [o.label for o in built.graph.objects] == [o.label for o in seen.graph.objects]
    assert built.graph.relationships == seen.graph.relationships  # relationships judge the built scene
    assert built.graph.objects != seen.graph.objects


@pytest.mark.parametrize("index", range(3))
def test_every_seen_object_is_the_tight_box_of_its_samples(index):
    _, scene = _pair(index, 0.0)
    xyz = np.concatenate([p for p, _ in _samples(scene)])
    ids = np.concatenate([i for _, i in _samples(scene)])
    for obj in scene.graph.objects:
        own = xyz[ids == obj.id]
        if len(own) < MIN_OBSERVED_SAMPLES:
            continue
        assert min(obj.size) >= MIN_BOX_EXTENT_M - 1e-4
        slack = Box(obj.center, tuple(v + 2e-4 for v in obj.size), obj.yaw)  # rounding to 0.1 mm
        assert slack.contains(own).all(), obj.label
        tight = Box.tight(own, obj.yaw, MIN_BOX_EXTENT_M)
        assert np.allclose(obj.size, tight.size, atol=2e-4)


def test_walls_and_floors_are_thin_slabs_on_their_visible_face():
    built, seen = _pair(1, 0.0)
    floor_top = max(o.center[2] + o.size[2] / 2 for o in built.graph.objects if o.label == "floor")
    for b, s in zip(built.graph.objects, seen.graph.objects, strict=True):
        if b.label == "floor":
            assert s.size[2] == pytest.approx(MIN_BOX_EXTENT_M, abs=0.02)
            assert s.center[2] == pytest.approx(floor_top, abs=0.02)  # on the surface, not below it
        if b.label == "wall" and min(s.size[:2]) < b.size[1]:
            thin = int(np.argmin(s.size[:2]))
            assert s.size[thin] < 0.08 < b.size[1] + 1e-9  # built walls are 10 cm behind the face
            assert s.size[2] < b.size[2]  # from floor to ceiling only


def test_imperfect_scans_keep_the_graph_gravity_aligned_and_barely_seen_objects_built():
    built, seen = _pair(2, 1.0)
    counts = np.bincount(np.concatenate([i[i >= 0] for _, i in _samples(seen)]), minlength=len(seen.graph.objects))
    for b, s, n in zip(built.graph.objects, seen.graph.objects, counts, strict=True):
        if n < MIN_OBSERVED_SAMPLES:
            assert (b.center, b.size) == (s.center, s.size)
        assert s.yaw == b.yaw


def test_observed_graph_measures_only_the_objects_it_has_samples_of():
    built, seen = _pair(0, 0.0)
    only_first = [(xyz[ids == 0], ids[ids == 0]) for xyz, ids in _samples(seen)]
    graph = observed_graph(built.graph, only_first)
    assert graph.objects[0] == seen.graph.objects[0] != built.graph.objects[0]
    assert graph.objects[1:] == built.graph.objects[1:]
    assert observed_graph(built.graph, []).objects == built.graph.objects


def test_unknown_box_convention_is_a_typed_error():
    from graphwrit3r.model.synth.config import SynthConfigError
    with pytest.raises(SynthConfigError, match="box_convention"):
        SynthConfig(box_convention="made up")
