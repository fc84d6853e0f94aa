"""Cleaning applied by every reader: drop non-finite rows, reject empty scans, bound the size.

Nothing is dropped silently: each reduction is counted in ``ReadReport.dropped`` under a stable
key (``non_finite``, ``downsampled``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from graphwrit3r.model.io.errors import ScanErrorCode, scan_error
from graphwrit3r.model.io.types import GaussianSplat, PointCloud, ReadReport
from graphwrit3r.model.io.voxelize import GridSpec, cell_keys, voxelize

MAX_KEY_COORD = 1 << 20  # cells per axis for which int64 cell keys cannot overflow
MAX_SEARCH_STEPS = 24


def _row_arrays(scan: PointCloud | GaussianSplat) -> dict[str, np.ndarray]:
    if isinstance(scan, GaussianSplat):
        return {"xyz": scan.xyz, "rgb": scan.rgb, "opacity": scan.opacity, "scale": scan.scale, "quat": scan.quat}
    arrays = {"xyz": scan.xyz, "rgb": scan.rgb_as_stored}  # 8-bit colours move as they are, unconverted
    if scan.normals is not None:
        arrays["normals"] = scan.normals
    return arrays


def _all_finite(values: np.ndarray) -> bool:
    """True when every value is finite, in one reduction and no temporary mask (a sum keeps NaN and ±Inf).

    A sum of finite values that overflows answers False too; the caller's exact row mask then
    finds nothing to drop, so the shortcut never drops a row by itself.
    """
    if values.size == 0 or values.dtype.kind in "biu":  # integers (8-bit colours) are always finite
        return True
    with np.errstate(over="ignore", invalid="ignore"):
        return bool(np.isfinite(np.add.reduce(values, axis=None)))


def _finite_rows(arrays: dict[str, np.ndarray]) -> np.ndarray | None:
    """Boolean row mask of fully finite rows, or None when every row is finite (the common case)."""
    if all(_all_finite(v) for v in arrays.values()):
        return None
    keep = np.ones(arrays["xyz"].shape[0], bool)
    for values in arrays.values():
        finite = np.isfinite(values)
        keep &= finite if finite.ndim == 1 else finite.all(axis=1)
    return keep


def _with_rows(scan, arrays: dict[str, np.ndarray]):
    return dataclasses.replace(scan, **arrays)


def take_rows(scan: PointCloud | GaussianSplat, keep: np.ndarray) -> PointCloud | GaussianSplat:
    """The rows of ``scan`` that ``keep`` selects (a mask or indices), every per-row array cut alike."""
    return _with_rows(scan, {k: v[keep] for k, v in _row_arrays(scan).items()})


def drop_non_finite(scan: PointCloud | GaussianSplat) -> PointCloud | GaussianSplat:
    """Remove rows with NaN/Inf in any attribute; count them in ``dropped["non_finite"]``."""
    arrays = _row_arrays(scan)
    keep = _finite_rows(arrays)
    if keep is None:
        return scan
    n_bad = int(keep.size - np.count_nonzero(keep))
    if n_bad:
        scan = take_rows(scan, keep)
        scan.report.dropped["non_finite"] = scan.report.dropped.get("non_finite", 0) + n_bad
    return scan


def _occupied_cells(xyz: np.ndarray, origin: np.ndarray, cell: float) -> int:
    cells = np.floor((xyz - origin) / cell).astype(np.int64)
    return int(np.unique(cell_keys(cells, MAX_KEY_COORD)).size)


def choose_cell_size(xyz: np.ndarray, budget: int) -> float:
    """Smallest cell size (found by bisection on a log scale) with at most ``budget`` occupied cells."""
    xyz = np.asarray(xyz, np.float64)
    origin = xyz.min(axis=0)
    extent = float(np.max(xyz.max(axis=0) - origin))
    hi = max(extent, 1e-6) * 1.000001 + 1e-9  # one cell holds everything
    lo = hi / (MAX_KEY_COORD - 2)
    if _occupied_cells(xyz, origin, lo) <= budget:
        return lo
    for _ in range(MAX_SEARCH_STEPS):
        mid = math.sqrt(lo * hi)
        if _occupied_cells(xyz, origin, mid) <= budget:
            hi = mid
        else:
            lo = mid
        if hi / lo < 1.02:
            break
    return hi


def _grid(xyz: np.ndarray, cell: float) -> GridSpec:
    origin = np.asarray(xyz, np.float64).min(axis=0)
    return GridSpec(origin=tuple(float(v) for v in origin), cell_size=cell, max_coord=MAX_KEY_COORD)


def downsample(scan: PointCloud | GaussianSplat, max_points: int) -> PointCloud | GaussianSplat:
    """Voxel-downsample to at most ``max_points`` rows at a cell size chosen to hit the budget.

    Point clouds: one point per cell, the mean of position, colour and normal (normals
    renormalised). Splats: per cell the most opaque splat is kept, since averaging rotations
    and scales does not give a meaningful Gaussian.
    """
    n = len(scan)
    if n <= max_points:
        return scan
    cell = choose_cell_size(scan.xyz, max_points)
    grid = _grid(scan.xyz, cell)
    if isinstance(scan, PointCloud):
        parts = [scan.xyz, scan.rgb] + ([scan.normals] if scan.normals is not None else [])
        vox = voxelize(scan.xyz, np.concatenate(parts, axis=1), grid)
        feats = vox.features
        normals = None
        if scan.normals is not None:
            normals = feats[:, 6:9]
            norm = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = np.where(norm > 1e-12, normals / np.maximum(norm, 1e-12), 0.0).astype(np.float32)
        out = dataclasses.replace(scan, xyz=np.ascontiguousarray(feats[:, 0:3]),
                                  rgb=np.ascontiguousarray(np.clip(feats[:, 3:6], 0, 1)), normals=normals)
    else:
        keys = cell_keys(grid.to_cells(scan.xyz), grid.max_coord)
        order = np.lexsort((-scan.opacity, keys))  # by cell, most opaque first
        first = np.ones(n, bool)
        first[1:] = keys[order][1:] != keys[order][:-1]
        keep = np.sort(order[first])
        out = take_rows(scan, keep)
    out.report.dropped["downsampled"] = out.report.dropped.get("downsampled", 0) + n - len(out)
    out.report.notes.append(f"voxel-downsampled from {n} to {len(out)} at cell size {cell:.4g} m")
    return out


def clean_scan(scan: PointCloud | GaussianSplat, max_points: int) -> PointCloud | GaussianSplat:
    """Drop non-finite rows, reject an empty result, downsample beyond ``max_points``; fills ``report.kept``."""
    if scan.report is None:
        scan.report = ReadReport(format="unknown", count=len(scan), kept=len(scan))
    scan = drop_non_finite(scan)
    if len(scan) == 0:
        raise scan_error(ScanErrorCode.EMPTY_SCAN, "the scan holds no finite points or splats",
                         count=scan.report.count, dropped=dict(scan.report.dropped))
    scan = downsample(scan, max_points)
    scan.report.kept = len(scan)
    return scan
