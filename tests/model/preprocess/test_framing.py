import numpy as np
import pytest

from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.model.preprocess.framing import floor_height, isolated_mask, robust_framing
from graphwrit3r.model.preprocess.scene import prepare_scene
from graphwrit3r.model.synth import generate_scene, scene_seed
from graphwrit3r.model.synth.scan_artifacts import ScanArtifacts, apply_artifacts


@pytest.fixture(scope="module")
def room():
    return generate_scene(scene_seed("test", 2))


def _origin(cloud: PointCloud, framing: str) -> np.ndarray:
    return np.array(prepare_scene(cloud, None, cell_size=0.025, max_voxels=4000, framing=framing).grid.origin)


def test_clean_scan_keeps_the_minimum_corner_convention(room):
    assert np.abs(_origin(room.point_cloud, "robust") - _origin(room.point_cloud, "extent")).max() < 0.01


def test_strays_and_points_under_the_floor_do_not_move_the_origin(room):
    noisy = apply_artifacts(room, ScanArtifacts(stray_fraction=0.003, under_floor_points=50, outlier_clusters=2),
                            np.random.default_rng(0))
    clean = _origin(room.point_cloud, "robust")
    assert np.abs(_origin(noisy.point_cloud, "robust") - clean).max() < 0.02
    assert (clean - _origin(noisy.point_cloud, "extent")).max() > 0.5  # the old framing is fooled


def test_floor_at_any_height_is_found(room):
    lowered = apply_artifacts(room, ScanArtifacts(offset=(0.0, 0.0, -1.3)), np.random.default_rng(0))
    floor_top = room.graph.objects[0].center[2] + room.graph.objects[0].size[2] / 2
    assert floor_height(lowered.point_cloud.xyz[:, 2].astype(np.float64)) == pytest.approx(floor_top - 1.3, abs=0.01)


def test_isolated_points_are_found_and_dropped_samples_map_to_no_voxel():
    rng = np.random.default_rng(1)
    plane = np.c_[rng.uniform(0, 2, (4000, 2)), rng.normal(0, 0.003, 4000)]
    lone = np.array([[10.0, 10.0, 3.0], [-5.0, 1.0, 1.0]])
    xyz = np.vstack([plane, lone])
    assert isolated_mask(xyz)[-2:].all() and not isolated_mask(xyz)[:-2].any()
    frame = robust_framing(xyz, None)
    assert frame.keep[1] is None and not frame.keep[0][-2:].any() and frame.dropped() >= 2
    cloud = PointCloud(xyz=xyz.astype(np.float32), rgb=np.full(xyz.shape, 0.5, np.float32))
    scene = prepare_scene(cloud, None, cell_size=0.025, max_voxels=0)
    assert (scene.point.sample_voxel[-2:] == -1).all() and (scene.point.sample_voxel[:-2] >= 0).all()
    assert scene.framed_out["point_cloud"] >= 2


def test_a_scan_without_a_floor_still_gets_an_origin():
    rng = np.random.default_rng(2)
    blob = rng.normal(0, 0.3, (3000, 3))
    frame = robust_framing(blob)
    assert not frame.floor_found
    assert np.all(np.array(frame.origin) <= np.quantile(blob, 0.01, axis=0))
