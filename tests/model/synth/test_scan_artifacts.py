import hashlib

import numpy as np
import pytest

from graphwrit3r.model.synth import SynthConfig, SynthConfigError, generate_scene, scene_seed
from graphwrit3r.model.synth.scan_artifacts import (
    ScanArtifacts,
    apply_artifacts,
    artifacts_from_dict,
    random_artifacts,
)
from graphwrit3r.model.synth.scene import ARTIFACT_STREAM


@pytest.fixture(scope="module")
def room():
    return generate_scene(scene_seed("test", 4))


def _rows(scene):
    return len(scene.point_cloud.xyz), len(scene.gaussians.xyz)


def test_clean_artifacts_leave_the_scene_alone(room):
    assert apply_artifacts(room, ScanArtifacts(), np.random.default_rng(0)) is room


def test_every_sample_keeps_an_object_id_and_added_geometry_has_none(room):
    out = apply_artifacts(room, ScanArtifacts(stray_fraction=0.01, outlier_clusters=2, under_floor_points=40),
                          np.random.default_rng(0))
    assert len(out.point_object_ids) == len(out.point_cloud.xyz) and len(out.splat_object_ids) == len(out.gaussians.xyz)
    added = len(out.point_cloud.xyz) - len(room.point_cloud.xyz)
    assert added > 40 and (out.point_object_ids == -1).sum() == added
    assert np.allclose(np.linalg.norm(out.gaussians.quat, axis=1), 1.0, atol=1e-4)


def test_points_under_the_floor_lie_below_it(room):
    out = apply_artifacts(room, ScanArtifacts(under_floor_points=50), np.random.default_rng(0))
    floor = room.graph.objects[0]
    floor_top = floor.center[2] + floor.size[2] / 2
    assert (out.point_cloud.xyz[:, 2] < floor_top - 0.04).sum() >= 50


def test_unscanned_wall_loses_all_its_points(room):
    out = apply_artifacts(room, ScanArtifacts(unscanned_walls=1), np.random.default_rng(0))
    walls = [o.id for o in room.graph.objects if o.label == "wall"]
    seen = [w for w in walls if (out.point_object_ids == w).any()]
    assert len(seen) == len(walls) - 1


def test_corridor_adds_geometry_behind_the_door(room):
    door = next(o for o in room.graph.objects if o.label == "door")
    out = apply_artifacts(room, ScanArtifacts(corridor_probability=1.0), np.random.default_rng(0))
    c, s = np.cos(door.yaw), np.sin(door.yaw)
    rel = out.point_cloud.xyz[:, :2] - np.asarray(door.center[:2])
    behind, along = rel @ np.array([-s, c]), rel @ np.array([c, s])  # the door's +y faces into the room
    near = (out.point_object_ids == -1) & (np.abs(along) < door.size[0]) & (behind > -4.0) & (behind < 0.5)
    assert near.sum() > 100 and np.mean(behind[near] < -0.1) > 0.8


def test_offset_moves_scan_and_graph_together(room):
    out = apply_artifacts(room, ScanArtifacts(offset=(1.0, -2.0, -1.3)), np.random.default_rng(0))
    shift = out.point_cloud.xyz.astype(np.float64).mean(axis=0) - room.point_cloud.xyz.astype(np.float64).mean(axis=0)
    assert len(out.point_cloud.xyz) == len(room.point_cloud.xyz) and shift == pytest.approx((1.0, -2.0, -1.3), abs=1e-4)
    assert out.graph.objects[3].center == pytest.approx(np.add(room.graph.objects[3].center, (1.0, -2.0, -1.3)))


def test_generator_applies_the_training_distribution_deterministically():
    cfg = SynthConfig(scan_artifact_strength=1.0)
    a, b = (generate_scene(scene_seed("train", 5), cfg) for _ in range(2))
    assert np.array_equal(a.point_cloud.xyz, b.point_cloud.xyz) and a.graph == b.graph
    clean = generate_scene(scene_seed("train", 5))
    assert clean.graph.relationships == a.graph.relationships


def test_random_artifacts_at_zero_strength_are_clean_and_dict_round_trip():
    assert random_artifacts(np.random.default_rng(0), 0.0).is_clean
    assert artifacts_from_dict({"offset": [0, 0, -1.3], "stray_fraction": 0.003}).offset == (0.0, 0.0, -1.3)
    with pytest.raises(ValueError):
        artifacts_from_dict({"strays": 1})


def _artifact_draws(share: float, count: int = 200) -> list[ScanArtifacts]:
    return [random_artifacts(np.random.default_rng([scene_seed("train", i), ARTIFACT_STREAM]), 1.0, share)
            for i in range(count)]


def test_corridor_share_sets_how_many_training_scans_open_their_doors():
    assert all(a.corridor_probability >= 0.5 for a in _artifact_draws(1.0))
    assert not any(a.corridor_probability for a in _artifact_draws(0.0))
    assert 0.4 < np.mean([a.corridor_probability > 0 for a in _artifact_draws(0.5)]) < 0.6
    with pytest.raises(SynthConfigError):
        SynthConfig(corridor_scan_share=1.5)


# sha256 (first 16 hex digits) of a v4 training scene with scan artifacts, made before corridor_scan_share
# existed: train 0 opens its doors, train 8 does not. As with test_v3's hashes, a CPU whose float kernels
# round differently may need these re-measured with the older code rather than edited to pass.
V4_ARTIFACT_HASHES = {0: "8bd9d9e19fc91aaf", 8: "9523eb96d8b3509d"}


@pytest.mark.parametrize("index", sorted(V4_ARTIFACT_HASHES))
def test_default_corridor_share_reproduces_the_v4_training_stream(index):
    cfg = SynthConfig.preset("v4", scan_artifact_strength=1.0, min_points=2000, max_points=4000, min_splats=2000,
                             max_splats=4000)
    s = generate_scene(scene_seed("train", index), cfg)
    digest = hashlib.sha256(s.graph.model_dump_json(exclude={"created_at"}).encode())
    for a in (s.point_cloud.xyz, s.point_object_ids, s.gaussians.xyz, s.splat_object_ids):
        digest.update(np.ascontiguousarray(a).tobytes())
    assert digest.hexdigest()[:16] == V4_ARTIFACT_HASHES[index]


def _leaves_agree(scene, door_id: int) -> bool:
    """Whether the point cloud and the splats show the door's leaf in one place (splat floaters blur
    what lies behind it, so only the leaf is compared)."""
    boxes = []
    for xyz, ids in ((scene.point_cloud.xyz, scene.point_object_ids), (scene.gaussians.xyz, scene.splat_object_ids)):
        seen = xyz[ids == door_id]
        boxes.append(np.concatenate([seen.min(axis=0), seen.max(axis=0)]))
    return bool(np.abs(boxes[0] - boxes[1]).max() < 0.1)


@pytest.mark.parametrize("shared", [True, False])
def test_shared_openings_show_both_modalities_one_open_door(room, shared):
    out = apply_artifacts(room, ScanArtifacts(corridor_probability=1.0), np.random.default_rng(1),
                          shared_openings=shared)
    door = next(o for o in room.graph.objects if o.label == "door")
    assert _leaves_agree(out, door.id) == shared  # unshared (generator v4): each opened it its own way


def test_generator_setting_shares_the_openings():
    cfg = SynthConfig.preset("v4", scan_artifact_strength=1.0, min_points=2000, max_points=4000, min_splats=2000,
                             max_splats=4000, shared_door_openings=True)
    s = generate_scene(scene_seed("train", 0), cfg)  # its scan opens doors (see the hashes below)
    doors = [o.id for o in s.graph.objects if o.label == "door"]
    assert doors and all(_leaves_agree(s, d) for d in doors)
