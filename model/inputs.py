"""From reader output to encoder input: one shared grid, voxel features, voxel budget."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graphwrit3r.model.alignment import YawAlignment
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.preprocess.rigid import RigidTransform
from graphwrit3r.model.voxelize import GridSpec, Voxels, shared_grid, subsample_voxels, voxelize


@dataclass
class EncoderInput:
    """One modality of one scene, ready for an encoder: cell coords [N, 3] int32, features [N, C] float32."""

    grid_coord: np.ndarray
    feat: np.ndarray
    sample_voxel: np.ndarray | None = None  # [S] int64 row of each input sample's voxel, -1 where the budget dropped it


@dataclass
class PreparedScene:
    grid: GridSpec
    point: EncoderInput | None
    splat: EncoderInput | None
    voxel_counts: dict[str, int]
    bin_origin: tuple[float, float, float]  # where position bin 0 lies (metres, aligned frame)
    alignment: YawAlignment = field(default_factory=YawAlignment)  # aligned frame -> gravity frame
    gravity: RigidTransform = field(default_factory=RigidTransform)  # input frame -> gravity frame (z up)


def canonical_quaternions(quat: np.ndarray) -> np.ndarray:
    """q and -q are one rotation; flip to w >= 0 so averaging and learning see one sign."""
    quat = np.asarray(quat, np.float32)
    sign = np.where(quat[:, :1] < 0, -1.0, 1.0).astype(np.float32)
    return quat * sign


def _budget(voxels: Voxels, max_voxels: int, seed: int) -> Voxels:
    return subsample_voxels(voxels, max_voxels, seed=seed) if max_voxels > 0 else voxels


def prepare_scene(
    point_cloud: PointCloud | None,
    gaussians: GaussianSplat | None,
    *,
    cell_size: float,
    max_voxels: int,
    seed: int = 0,
    bin_margin: float = 0.0,
) -> PreparedScene:
    """Voxelize both modalities on one grid whose origin is the minimum corner of their union.

    Position bins start ``bin_margin`` metres below that corner: a scan sees only the inner face
    of a wall, so the wall's box centre lies outside the scanned points.
    """
    from graphwrit3r.model.encoders import point_features, splat_features

    if point_cloud is None and gaussians is None:
        raise ValueError("need a point cloud, Gaussian splats, or both")
    grid = shared_grid(
        point_cloud.xyz if point_cloud is not None else None,
        gaussians.xyz if gaussians is not None else None,
        cell_size=cell_size,
    )
    origin = np.asarray(grid.origin)
    point = splat = None
    counts: dict[str, int] = {}
    if point_cloud is not None:
        rel = (np.asarray(point_cloud.xyz, np.float64) - origin).astype(np.float32)
        vox = _budget(voxelize(point_cloud.xyz, np.concatenate([rel, point_cloud.rgb], 1), grid), max_voxels, seed)
        counts["point_cloud"] = len(vox)
        feat = np.asarray(point_features(vox.features[:, :3], vox.features[:, 3:6]), np.float32)
        point = EncoderInput(grid_coord=vox.coords, feat=feat, sample_voxel=vox.inverse)
    if gaussians is not None:
        raw = np.concatenate(
            [
                gaussians.rgb,
                gaussians.opacity.reshape(-1, 1),
                canonical_quaternions(gaussians.quat),
                np.log(np.clip(gaussians.scale, 1e-6, None)),
            ],
            axis=1,
        )
        vox = _budget(voxelize(gaussians.xyz, raw, grid), max_voxels, seed)
        counts["gaussians"] = len(vox)
        f = vox.features
        quat = f[:, 4:8] / np.clip(np.linalg.norm(f[:, 4:8], axis=1, keepdims=True), 1e-8, None)
        feat = np.asarray(splat_features(f[:, 0:3], f[:, 3], quat, np.exp(f[:, 8:11])), np.float32)
        splat = EncoderInput(grid_coord=vox.coords, feat=feat, sample_voxel=vox.inverse)
    bin_origin = tuple(float(o) - bin_margin for o in grid.origin)
    return PreparedScene(grid=grid, point=point, splat=splat, voxel_counts=counts, bin_origin=bin_origin)
