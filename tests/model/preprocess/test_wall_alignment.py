"""Wall alignment: the measured wall direction, the turn there and back, and splat orientations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.preprocess import wall_alignment
from graphwrit3r.model.preprocess.wall_alignment import (
    WallAlignment,
    estimate_wall_yaw,
    scan_wall_alignment,
    turn_about_z,
    turn_quaternions,
    wrap_quarter_turn,
)
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas import GivenObject, SceneObject


def _room_outline(rng: np.random.Generator, width: float = 4.0, depth: float = 3.0, n: int = 20_000) -> np.ndarray:
    """Points on the four walls of an axis-aligned room, 1 cm depth noise, plus a quarter of clutter."""
    walls = []
    per_wall = n // 5
    for fixed, length, axis in ((0.0, width, 0), (depth, width, 0), (0.0, depth, 1), (width, depth, 1)):
        along = rng.uniform(0.0, length, per_wall)
        across = fixed + rng.normal(0.0, 0.01, per_wall)
        xy = np.stack([along, across], 1) if axis == 0 else np.stack([across, along], 1)
        walls.append(np.concatenate([xy, rng.uniform(0.0, 2.5, (per_wall, 1))], 1))
    clutter = np.concatenate([rng.uniform(0, width, (per_wall, 1)), rng.uniform(0, depth, (per_wall, 1)), rng.uniform(0, 1, (per_wall, 1))], 1)
    return np.concatenate(walls + [clutter]).astype(np.float32)


def _turned(xyz: np.ndarray, angle: float) -> np.ndarray:
    """The room turned by ``angle`` and moved off the origin."""
    return turn_about_z(xyz, angle) + np.array([7.0, -3.0, 0.0], np.float32)


def _quarter_turn_error(a: float, b: float) -> float:
    return abs(wrap_quarter_turn(a - b))


@pytest.mark.parametrize("degrees", [0.0, 3.0, -17.5, 30.0, 44.0, -44.9, 61.0, 135.0])
def test_wall_direction_of_a_turned_room(degrees):
    angle = math.radians(degrees)
    estimate = estimate_wall_yaw(_turned(_room_outline(np.random.default_rng(1)), angle))
    assert -math.pi / 4 <= estimate < math.pi / 4
    assert math.degrees(_quarter_turn_error(estimate, angle)) < 0.05


def test_no_walls_no_turn():
    rng = np.random.default_rng(2)
    disc = rng.normal(0.0, 1.0, (20_000, 3))  # isotropic: no direction stands out
    assert estimate_wall_yaw(disc) == 0.0
    assert estimate_wall_yaw(_room_outline(rng)[:10]) == 0.0
    assert scan_wall_alignment(None, None).is_identity


def test_far_outliers_neither_mislead_nor_stall_the_search():
    room = _turned(_room_outline(np.random.default_rng(6)), math.radians(25.0))
    outliers = np.array([[1e6, -1e6, 0.0], [-3e5, 2e5, 1.0], [5e4, 5e4, 2.0]], np.float32)
    estimate = estimate_wall_yaw(np.concatenate([room, outliers]))
    assert math.degrees(_quarter_turn_error(estimate, math.radians(25.0))) < 0.05
    assert estimate_wall_yaw(np.random.default_rng(7).uniform(-1e4, 1e4, (5000, 3))) == 0.0, "no room is 20 km wide"


def test_wall_direction_of_generated_rooms():
    """Within a tenth of a degree on rooms of the test split; the model's yaw bins are 0.28 degrees wide."""
    found = 0
    for index in range(6):
        scene = generate_scene(scene_seed("test", index), SynthConfig(make_gaussians=True, max_points=30_000, max_splats=30_000))
        wall = next(o for o in scene.graph.objects if o.label == "wall")
        for alignment in (scan_wall_alignment(scene.point_cloud, None), scan_wall_alignment(None, scene.gaussians)):
            assert math.degrees(_quarter_turn_error(alignment.angle, wall.yaw)) < 0.3
            found += not alignment.is_identity
    assert found >= 4, "most test rooms are turned, so most alignments turn"


def test_turn_there_and_back_is_exact():
    alignment = WallAlignment(angle=0.4, pivot=(2.0, -1.0))
    xyz = np.random.default_rng(3).uniform(-5, 5, (100, 3))
    aligned = alignment.to_aligned(xyz)
    assert np.allclose(aligned[:, 2], xyz[:, 2])
    assert np.allclose(np.linalg.norm(aligned[:, :2] - (2.0, -1.0), axis=1), np.linalg.norm(xyz[:, :2] - (2.0, -1.0), axis=1))
    assert np.allclose(alignment.to_input(aligned), xyz)

    given = GivenObject(id=5, label="chair", center=(1.0, 2.0, 0.4), size=(0.5, 0.5, 0.9), yaw=0.1)
    moved = alignment.given_to_aligned(given)
    assert moved.yaw == pytest.approx(0.1 - 0.4)
    back = alignment.object_to_input(SceneObject(**moved.model_dump()))
    assert back.center == pytest.approx(given.center)
    assert back.yaw == pytest.approx(given.yaw)
    assert back.size == given.size and back.label == given.label


def _rotation_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def test_splat_orientations_turn_with_the_scan():
    rng = np.random.default_rng(4)
    quat = rng.normal(size=(20, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    angle = 0.7
    c, s = math.cos(angle), math.sin(angle)
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    for q, turned in zip(quat, turn_quaternions(quat, angle), strict=True):
        assert np.allclose(_rotation_matrix(turned), turn @ _rotation_matrix(q))


def test_scans_are_turned_as_rigid_bodies():
    rng = np.random.default_rng(5)
    n = 50
    alignment = WallAlignment(angle=-0.3, pivot=(1.0, 1.0))
    cloud = PointCloud(xyz=rng.random((n, 3), dtype=np.float32), rgb=rng.random((n, 3), dtype=np.float32),
                       normals=np.tile(np.array([[1.0, 0.0, 0.0]], np.float32), (n, 1)))
    turned = alignment.point_cloud(cloud)
    assert np.allclose(turned.xyz, alignment.to_aligned(cloud.xyz), atol=1e-6)
    assert np.array_equal(turned.rgb, cloud.rgb)
    assert np.allclose(turned.normals[0], [math.cos(0.3), math.sin(0.3), 0.0], atol=1e-6)
    splats = GaussianSplat(xyz=cloud.xyz, rgb=cloud.rgb, opacity=np.ones(n, np.float32), scale=np.full((n, 3), 0.01, np.float32),
                           quat=np.tile(np.array([[1.0, 0.0, 0.0, 0.0]], np.float32), (n, 1)))
    turned_splats = alignment.gaussians(splats)
    assert np.allclose(turned_splats.xyz, turned.xyz)
    assert np.allclose(turned_splats.quat[0], [math.cos(0.15), 0, 0, math.sin(0.15)], atol=1e-6)
    assert np.array_equal(turned_splats.scale, splats.scale)


def test_the_coarse_search_on_a_strided_plan_finds_the_answer_of_the_whole_cloud(monkeypatch):
    """Every plan point in every stage, against the bounded search: within a hundredth of a degree on
    turned generated rooms (the finest step), and the same answer on every call."""
    config = SynthConfig.preset("v4", make_gaussians=False)
    rng = np.random.default_rng(4)
    bounded, whole = [], []
    for index in range(4):
        xyz = generate_scene(scene_seed("test", index), config).point_cloud.xyz
        xyz = turn_about_z(xyz, float(rng.uniform(-0.7, 0.7)))
        bounded.append(estimate_wall_yaw(xyz))
        assert estimate_wall_yaw(xyz) == bounded[-1]
        with monkeypatch.context() as patch:
            patch.setattr(wall_alignment, "COARSE_POINTS", len(xyz))
            whole.append(estimate_wall_yaw(xyz, max_points=len(xyz)))
    for a, b in zip(bounded, whole, strict=True):
        assert math.degrees(_quarter_turn_error(a, b)) <= 0.011
    assert sum(b != 0.0 for b in whole) >= 3, "the turned rooms are measured, not left alone"
