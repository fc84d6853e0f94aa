"""From reader output to encoder input: one shared grid, voxel features, voxel budget."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.io.voxelize import GridSpec, Voxels, shared_grid, subsample_voxels, voxelize
from graphwrit3r.model.preprocess.framing import robust_framing
from graphwrit3r.model.preprocess.rigid import RigidTransform
from graphwrit3r.model.preprocess.wall_alignment import WallAlignment

FRAMINGS = ("robust", "extent")  # see model/preprocess/framing.py; "extent": the minimum corner of all points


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
    wall_alignment: WallAlignment = field(default_factory=WallAlignment)  # aligned frame -> gravity frame
    gravity: RigidTransform = field(default_factory=RigidTransform)  # input frame -> gravity frame (z up)
    framed_out: dict[str, int] = field(default_factory=dict)  # samples left off the grid, per input


def canonical_quaternions(quat: np.ndarray) -> np.ndarray:
    """q and -q are one rotation; flip to w >= 0 so averaging and learning see one sign."""
    quat = np.asarray(quat, np.float32)
    sign = np.where(quat[:, :1] < 0, -1.0, 1.0).astype(np.float32)
    return quat * sign


def _budget(voxels: Voxels, max_voxels: int, seed: int) -> Voxels:
    return subsample_voxels(voxels, max_voxels, seed=seed) if max_voxels > 0 else voxels


def _rows(values: np.ndarray, keep: np.ndarray | None) -> np.ndarray:
    return values if keep is None else values[keep]


def _sample_voxel(inverse: np.ndarray, keep: np.ndarray | None) -> np.ndarray:
    """Each input sample's voxel row; -1 for samples the framing left off the grid."""
    if keep is None:
        return inverse
    full = np.full(keep.shape[0], -1, np.int64)
    full[keep] = inverse
    return full


def prepare_scene(
    point_cloud: PointCloud | None,
    gaussians: GaussianSplat | None,
    *,
    cell_size: float,
    max_voxels: int,
    seed: int = 0,
    bin_margin: float = 0.0,
    framing: str = "robust",
) -> PreparedScene:
    """Voxelize both modalities on one grid.

    With ``framing="robust"`` the origin is measured from the scan's surfaces (the floor, a low
    percentile of the plan; ``model/preprocess/framing.py``) and isolated points stay off the
    grid; ``"extent"`` takes the minimum corner of all points. Position bins start
    ``bin_margin`` metres below the origin: a scan sees only the inner face of a wall, so the
    wall's box centre lies outside the scanned points.
    """
    from graphwrit3r.model.encoders import point_features, splat_features

    if point_cloud is None and gaussians is None:
        raise ValueError("need a point cloud, Gaussian splats, or both")
    if framing not in FRAMINGS:
        raise ValueError(f"framing must be one of {FRAMINGS}")
    point_xyz = point_cloud.xyz if point_cloud is not None else None
    splat_xyz = gaussians.xyz if gaussians is not None else None
    keep: list[np.ndarray | None] = [None, None]
    if framing == "robust":
        frame = robust_framing(point_xyz, splat_xyz)
        keep = frame.keep
        grid = GridSpec(origin=frame.origin, cell_size=cell_size)
    else:
        grid = shared_grid(point_xyz, splat_xyz, cell_size=cell_size)
    origin = np.asarray(grid.origin)
    point = splat = None
    counts: dict[str, int] = {}
    framed_out: dict[str, int] = {}
    if point_cloud is not None:
        xyz, rgb = _rows(point_cloud.xyz, keep[0]), _rows(point_cloud.rgb, keep[0])
        rel = (np.asarray(xyz, np.float64) - origin).astype(np.float32)
        vox = _budget(voxelize(xyz, np.concatenate([rel, rgb], 1), grid), max_voxels, seed)
        counts["point_cloud"] = len(vox)
        framed_out["point_cloud"] = len(point_cloud.xyz) - len(xyz)
        feat = np.asarray(point_features(vox.features[:, :3], vox.features[:, 3:6]), np.float32)
        point = EncoderInput(grid_coord=vox.coords, feat=feat, sample_voxel=_sample_voxel(vox.inverse, keep[0]))
    if gaussians is not None:
        k = keep[1]
        raw = np.concatenate(
            [
                _rows(gaussians.rgb, k),
                _rows(gaussians.opacity, k).reshape(-1, 1),
                canonical_quaternions(_rows(gaussians.quat, k)),
                np.log(np.clip(_rows(gaussians.scale, k), 1e-6, None)),
            ],
            axis=1,
        )
        vox = _budget(voxelize(_rows(gaussians.xyz, k), raw, grid), max_voxels, seed)
        counts["gaussians"] = len(vox)
        framed_out["gaussians"] = len(gaussians.xyz) - len(raw)
        f = vox.features
        quat = f[:, 4:8] / np.clip(np.linalg.norm(f[:, 4:8], axis=1, keepdims=True), 1e-8, None)
        feat = np.asarray(splat_features(f[:, 0:3], f[:, 3], quat, np.exp(f[:, 8:11])), np.float32)
        splat = EncoderInput(grid_coord=vox.coords, feat=feat, sample_voxel=_sample_voxel(vox.inverse, k))
    bin_origin = tuple(float(o) - bin_margin for o in grid.origin)
    return PreparedScene(grid=grid, point=point, splat=splat, voxel_counts=counts, bin_origin=bin_origin,
                         framed_out=framed_out)
