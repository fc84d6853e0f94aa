"""Rigid transforms of whole scans: point positions and normals, splat centres and orientations.

A transform maps ``p -> R p + t``. Splats turn as rigid bodies (their quaternions are
premultiplied by ``R``'s), so a turned capture renders the same scene turned.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from graphwrit3r.model.io.types import GaussianSplat, PointCloud


def _identity() -> np.ndarray:
    return np.eye(3)


@dataclass(frozen=True)
class RigidTransform:
    """``p -> rotation @ p + translation`` (float64; rotation proper orthonormal)."""

    rotation: np.ndarray = field(default_factory=_identity)  # [3, 3]
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [3]

    @classmethod
    def about(cls, rotation: np.ndarray, pivot: np.ndarray) -> RigidTransform:
        """The turn by ``rotation`` that keeps ``pivot`` in place."""
        rotation = np.asarray(rotation, np.float64)
        pivot = np.asarray(pivot, np.float64)
        return cls(rotation, pivot - rotation @ pivot)

    @property
    def is_identity(self) -> bool:
        return bool(np.array_equal(self.rotation, np.eye(3)) and not self.translation.any())

    def then(self, other: RigidTransform) -> RigidTransform:
        """This transform followed by ``other``."""
        return RigidTransform(other.rotation @ self.rotation, other.rotation @ self.translation + other.translation)

    def inverse(self) -> RigidTransform:
        rt = self.rotation.T
        return RigidTransform(rt, -rt @ self.translation)

    def matrix(self) -> list[list[float]]:
        """The row-major 4x4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.rotation, self.translation
        return [[float(v) for v in row] for row in m]

    def points(self, xyz: np.ndarray) -> np.ndarray:
        """Rows [N, 3] transformed (float64 math, the input's dtype)."""
        xyz = np.asarray(xyz)
        return (xyz.astype(np.float64) @ self.rotation.T + self.translation).astype(xyz.dtype)

    def directions(self, vectors: np.ndarray) -> np.ndarray:
        """Rows [N, 3] turned, not moved (normals)."""
        vectors = np.asarray(vectors)
        return (vectors.astype(np.float64) @ self.rotation.T).astype(vectors.dtype)

    def quaternions(self, quat: np.ndarray) -> np.ndarray:
        """Splat orientations (w-first) premultiplied by the rotation."""
        quat = np.asarray(quat)
        if len(quat) == 0:
            return quat
        turned = Rotation.from_matrix(self.rotation) * Rotation.from_quat(quat.astype(np.float64), scalar_first=True)
        return turned.as_quat(scalar_first=True).astype(quat.dtype)

    def point_cloud(self, cloud: PointCloud) -> PointCloud:
        if self.is_identity:
            return cloud
        normals = None if cloud.normals is None else self.directions(cloud.normals)
        return replace(cloud, xyz=self.points(cloud.xyz), normals=normals)

    def gaussians(self, splats: GaussianSplat) -> GaussianSplat:
        if self.is_identity:
            return splats
        return replace(splats, xyz=self.points(splats.xyz), quat=self.quaternions(splats.quat))
