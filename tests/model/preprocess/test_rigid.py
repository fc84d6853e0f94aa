import numpy as np
from scipy.spatial.transform import Rotation

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.preprocess.rigid import RigidTransform


def _turn(seed: int) -> np.ndarray:
    return Rotation.random(random_state=seed).as_matrix()


def test_about_keeps_the_pivot_and_inverse_undoes_it():
    transform = RigidTransform.about(_turn(0), np.array([1.0, 2.0, 3.0]))
    assert np.allclose(transform.points(np.array([[1.0, 2.0, 3.0]])), [[1.0, 2.0, 3.0]])
    xyz = np.random.default_rng(0).normal(size=(50, 3))
    back = transform.then(transform.inverse())
    assert np.allclose(back.points(xyz), xyz) and np.allclose(back.rotation, np.eye(3))


def test_matrix_is_the_homogeneous_form():
    transform = RigidTransform(_turn(1), np.array([0.5, -1.0, 2.0]))
    m = np.array(transform.matrix())
    xyz = np.random.default_rng(1).normal(size=(20, 3))
    assert np.allclose((np.c_[xyz, np.ones(20)] @ m.T)[:, :3], transform.points(xyz))
    assert m[3].tolist() == [0.0, 0.0, 0.0, 1.0]


def test_splats_turn_as_rigid_bodies():
    """A splat's axes turn with the scan: its rotation matrix is premultiplied by the turn."""
    rotation = _turn(2)
    quat = Rotation.random(5, random_state=3).as_quat(scalar_first=True).astype(np.float32)
    splats = GaussianSplat(
        xyz=np.zeros((5, 3), np.float32),
        rgb=np.zeros((5, 3), np.float32),
        opacity=np.ones(5, np.float32),
        scale=np.ones((5, 3), np.float32),
        quat=quat,
    )
    turned = RigidTransform(rotation).gaussians(splats)
    before = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    after = Rotation.from_quat(turned.quat, scalar_first=True).as_matrix()
    assert np.allclose(after, rotation @ before, atol=1e-5)
    assert turned.quat.dtype == np.float32


def test_point_cloud_normals_turn_but_do_not_move():
    cloud = PointCloud(
        xyz=np.ones((3, 3), np.float32), rgb=np.zeros((3, 3), np.float32), normals=np.eye(3, dtype=np.float32)
    )
    transform = RigidTransform(_turn(4), np.array([5.0, 0.0, 0.0]))
    moved = transform.point_cloud(cloud)
    assert np.allclose(moved.normals, transform.rotation.T, atol=1e-6)  # row i is R e_i
    assert np.allclose(moved.xyz, transform.points(cloud.xyz), atol=1e-6)
    assert RigidTransform().point_cloud(cloud) is cloud
