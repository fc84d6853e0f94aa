"""Gravity from the scan: y-up and y-down files come back z-up, tilts are levelled, z-up rooms stay put."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graphwrit3r.model.evaluation.robustness.conditions import Y_DOWN_FILE, Y_UP_FILE
from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.model.preprocess.gravity import (
    CONE_DEG,
    MAX_NORMAL_POINTS,
    _cone_votes,
    _hemisphere,
    _sample,
    _vertical_axis,
    estimate_up,
    furniture_skews,
    manhattan_axes,
    planar_normals,
    scan_gravity,
    turn_to_z,
)
from graphwrit3r.model.preprocess.rigid import RigidTransform
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas import UpAxis

SMALL = SynthConfig(make_gaussians=False, min_points=8_000, max_points=12_000)


@pytest.fixture(scope="module")
def rooms():
    """A plain room and one with a ceiling (whose mass is spread evenly between floor and ceiling)."""
    plain = generate_scene(scene_seed("test", 0), SMALL)
    ceiling = generate_scene(scene_seed("test", 2), SynthConfig(make_gaussians=False, min_points=8_000, max_points=12_000, ceiling_probability=1.0))
    return [plain.point_cloud, ceiling.point_cloud]


def _up_error_deg(file_from_canonical: RigidTransform, cloud: PointCloud) -> tuple[float, RigidTransform]:
    """Angle between canonical +z and the graph frame's +z, after the file is levelled by auto."""
    gravity = scan_gravity(file_from_canonical.point_cloud(cloud), None, UpAxis.AUTO)
    total = file_from_canonical.then(gravity)
    up = total.rotation @ np.array([0.0, 0.0, 1.0])
    return math.degrees(math.acos(min(1.0, float(up[2])))), total


def test_auto_leaves_z_up_rooms_as_they_are(rooms):
    for cloud in rooms:
        assert scan_gravity(cloud, None, UpAxis.AUTO).is_identity


@pytest.mark.parametrize("file_axes", [Y_UP_FILE, Y_DOWN_FILE], ids=["y_up", "y_down"])
def test_auto_turns_y_up_and_y_down_files_back_exactly(rooms, file_axes):
    for cloud in rooms:
        error, total = _up_error_deg(RigidTransform(file_axes), cloud)
        assert error == 0.0
        assert np.allclose(total.rotation, np.eye(3)) and np.allclose(total.translation, 0.0)


def test_auto_levels_a_tilt_about_the_scan(rooms):
    for cloud in rooms:
        centre = cloud.xyz.mean(axis=0)
        tilt = RigidTransform.about(Rotation.from_rotvec(math.radians(1.5) * np.array([0.6, 0.8, 0.0])).as_matrix(), centre)
        error, total = _up_error_deg(tilt, cloud)
        assert error < 0.3
        assert np.linalg.norm(total.points(centre[None])[0] - centre) < 0.05  # levelled in place


def test_explicit_axes_are_exact_quarter_turns():
    assert scan_gravity(None, None, UpAxis.Z).is_identity
    assert np.array_equal(scan_gravity(None, None, UpAxis.Y).rotation.round(12), Y_UP_FILE.T)
    assert np.array_equal(scan_gravity(None, None, UpAxis.NEG_Y).rotation.round(12), Y_DOWN_FILE.T)


def test_turn_to_z_is_a_proper_rotation_taking_up_to_z():
    rng = np.random.default_rng(0)
    for up in [*rng.normal(size=(20, 3)), np.array([0, 0, -1.0]), np.array([0, 0, 1.0])]:
        r = turn_to_z(up)
        assert np.allclose(r @ (up / np.linalg.norm(up)), [0, 0, 1], atol=1e-9)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(r), 1.0)


def test_too_few_flat_points_means_no_estimate():
    rng = np.random.default_rng(0)
    assert estimate_up(rng.normal(size=(100, 3))) is None
    blob = PointCloud(xyz=rng.normal(size=(3000, 3)).astype(np.float32), rgb=np.zeros((3000, 3), np.float32))
    assert scan_gravity(blob, None, UpAxis.AUTO).is_identity  # noise has no planes: the file's z is kept


FILE_AXES = np.eye(3)  # Manhattan axes along the file's x, y, z


def test_a_file_z_that_could_be_a_storey_is_kept_when_y_is_not_clearly_up():
    assert _vertical_axis(FILE_AXES, np.array([5.0, 2.8, 3.0]), np.array([0.3, 0.3, -0.05])) == 2  # z's mass low: a z-up room
    assert _vertical_axis(FILE_AXES, np.array([5.0, 2.8, 2.0]), np.array([0.3, 0.05, 0.02])) == 2  # y's mass not at one end
    assert _vertical_axis(FILE_AXES, np.array([5.0, 4.5, 2.0]), np.array([0.3, 0.3, 0.0])) == 2  # y taller than a room
    assert _vertical_axis(FILE_AXES, np.array([5.0, 1.5, 3.0]), np.array([0.3, 0.3, 0.0])) == 2  # y lower than a room


def test_y_is_up_when_z_is_deeper_than_a_storey_or_when_only_y_looks_like_gravity():
    assert _vertical_axis(FILE_AXES, np.array([5.0, 2.8, 6.0]), np.array([0.0, 0.0, 0.0])) == 1
    assert _vertical_axis(FILE_AXES, np.array([5.0, 2.8, 2.0]), np.array([0.3, -0.2, 0.01])) == 1
    assert _vertical_axis(FILE_AXES, np.array([5.0, 3.8, 6.0]), np.array([0.0, 0.0, 0.0])) is None  # neither: keep the file


def test_a_room_rotated_off_the_file_y_has_no_y_candidate():
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    axes = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    assert _vertical_axis(axes, np.array([5.0, 2.8, 2.0]), np.array([0.3, -0.3, 0.0])) == 2
    assert _vertical_axis(axes, np.array([5.0, 2.8, 6.0]), np.array([0.3, -0.3, 0.0])) is None


@pytest.mark.parametrize("room_type", ["hallway", "bathroom"])
def test_auto_keeps_z_up_rooms_with_scan_artifacts_on_z(room_type):
    """Narrow rooms with strays, unscanned walls and corridors: z stays up (a tilt may be levelled)."""
    config = SynthConfig.preset("v3", scan_artifact_strength=1.0, make_gaussians=False, room_types=[room_type],
                                min_points=8_000, max_points=12_000)
    for index in range(2):
        cloud = generate_scene(scene_seed("test", 1000 + index), config).point_cloud
        gravity = scan_gravity(cloud, None, UpAxis.AUTO)
        up = gravity.rotation @ np.array([0.0, 0.0, 1.0])
        assert math.degrees(math.acos(min(1.0, float(up[2])))) <= 5.0


def test_furniture_skew_leaves_out_floor_ceiling_and_walls():
    """A box of walls with furniture near its floor: only the furniture counts, and it lies low along z."""
    rng = np.random.default_rng(0)
    walls = rng.uniform([0, 0, 0], [4, 3, 2.7], size=(4000, 3))
    walls[np.arange(4000), rng.integers(0, 3, 4000)] = 0.0  # every point on one of the three low planes
    furniture = rng.uniform([0.5, 0.5, 0.25], [3.5, 2.5, 0.9], size=(1000, 3))
    top = np.array([[4.0, 3.0, 2.7]])  # the far corner, so the extents are the box's
    skews = furniture_skews(np.concatenate([walls, furniture, top.repeat(50, axis=0)]))
    assert skews[2] < -0.2  # mass low along z
    assert abs(skews[0]) < 0.05 and abs(skews[1]) < 0.05  # centred across the floor
    assert np.array_equal(furniture_skews(walls), np.zeros(3))  # nothing inside the planes: no evidence


def test_furniture_lying_clearly_low_along_y_turns_a_room_whose_z_could_be_a_storey():
    extents, skews = np.array([5.0, 2.8, 3.0]), np.array([0.3, 0.05, 0.05])  # all-point skews decide nothing
    assert _vertical_axis(FILE_AXES, extents, skews, np.array([0.0, -0.28, 0.05])) == 1
    assert _vertical_axis(FILE_AXES, extents, skews, np.array([0.0, -0.28, 0.26])) == 2  # z's furniture is nearly as low
    assert _vertical_axis(FILE_AXES, np.array([5.0, 3.8, 3.0]), skews, np.array([0.0, -0.4, 0.0])) == 2  # y taller than a room


# generated rooms that the all-point mass skews could not tell from z-up ones (a room as deep along
# its y as it is tall, furniture along one wall, a kitchen's counters all in one half); the furniture alone can
HARD_ROOMS = [("v3", 303), ("v3", 310), ("v4", 0), ("v4", 2)]


@pytest.fixture(scope="module")
def hard_rooms():
    clouds = []
    for preset, index in HARD_ROOMS:
        artifacts = {"scan_artifact_strength": 1.0} if preset == "v3" else {}
        config = SynthConfig.preset(preset, make_gaussians=False, **artifacts)
        clouds.append(generate_scene(scene_seed("test", index), config).point_cloud)
    return clouds


@pytest.mark.parametrize("file_axes", [Y_UP_FILE, Y_DOWN_FILE], ids=["y_up", "y_down"])
def test_auto_turns_back_y_files_of_rooms_as_deep_as_they_are_tall(hard_rooms, file_axes):
    for cloud in hard_rooms:
        error, _ = _up_error_deg(RigidTransform(file_axes), cloud)
        assert error < 1.0


def test_auto_keeps_the_same_rooms_z_up(hard_rooms):
    for cloud in hard_rooms:
        error, _ = _up_error_deg(RigidTransform(), cloud)
        assert error < 1.0


def test_cone_votes_count_the_normals_within_the_cone_of_each_direction():
    """The k-d tree count is the plain count of |n . d| >= cos(cone) over all pairs."""
    rng = np.random.default_rng(3)
    normals = rng.normal(size=(3000, 3))
    normals[:1000] = [0.0, 0.0, 1.0] + 0.03 * rng.normal(size=(1000, 3))  # a floor's worth of one direction
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    directions = _hemisphere(2000)
    plain = (np.abs(normals @ directions.T) >= math.cos(math.radians(CONE_DEG))).sum(axis=0)
    assert np.array_equal(_cone_votes(normals, directions), plain)
    assert plain.max() >= 900  # the peak is really counted


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(a @ b)))))


def test_normals_of_a_strided_sample_find_the_axes_of_every_points_normals():
    """Normals at every k-th point (neighbours from the whole sample) give the Manhattan axes that
    normals at every point give, within a tenth of a degree, the same on every call."""
    config = SynthConfig.preset("v3", scan_artifact_strength=1.0, make_gaussians=False,
                                min_points=40_000, max_points=40_000)
    for index in range(3):
        cloud = generate_scene(scene_seed("test", 20 + index), config).point_cloud
        xyz = _sample(cloud, None, 0)
        assert len(xyz) > 2 * MAX_NORMAL_POINTS
        tilt = Rotation.from_euler("xy", [1.5, -1.0], degrees=True).as_matrix()  # off every bin of the vote
        xyz = xyz @ tilt.T
        strided = planar_normals(xyz)
        assert len(strided) < len(xyz) // 2  # the bounded set is what is measured
        axes = manhattan_axes(strided)
        every = manhattan_axes(planar_normals(xyz, max_points=len(xyz)))
        for row in axes:
            assert min(_angle_deg(row, other) for other in every) < 0.1
        assert np.array_equal(axes, manhattan_axes(planar_normals(xyz)))
