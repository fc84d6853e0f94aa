"""One shared voxel grid for both modalities.

Point clouds and splats of the same scene must land in the same cells so that their encoder
tokens can be fused and aligned voxel by voxel; hence one origin (the minimum corner of the
union of all inputs) and one cell size for everything.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graphwrit3r.model.io.types import ScanFormatError

DEFAULT_CELL_SIZE = 0.025  # 32 m / 1280 bins, SpatialLM's grid
DEFAULT_MAX_COORD = 1280  # cells per axis


@dataclass(frozen=True)
class GridSpec:
    """Origin (metres, float64) and cell size of the shared grid."""

    origin: tuple[float, float, float]
    cell_size: float = DEFAULT_CELL_SIZE
    max_coord: int = DEFAULT_MAX_COORD

    def to_cells(self, xyz: np.ndarray) -> np.ndarray:
        """Integer cell coordinates [N, 3] (int32); raises if the scene exceeds the grid."""
        cells = np.array(xyz, np.float64)  # in-place arithmetic below: one temporary, not four
        cells -= np.asarray(self.origin)
        cells /= self.cell_size
        np.floor(cells, out=cells)
        if cells.size and (cells.min() < 0 or cells.max() >= self.max_coord):
            extent = self.max_coord * self.cell_size
            raise ScanFormatError(
                "scene_too_large",
                f"scan extends beyond the {extent:.1f} m grid ({self.max_coord} cells of {self.cell_size} m)",
                {"max_extent_m": extent},
            )
        return cells.astype(np.int32)

    def cell_centers(self, cells: np.ndarray) -> np.ndarray:
        """Metres (float64) of the centres of the given cells, in the input frame."""
        return (np.asarray(cells, np.float64) + 0.5) * self.cell_size + np.asarray(self.origin)

    def to_dict(self) -> dict:
        return {"origin": list(self.origin), "cell_size": self.cell_size, "max_coord": self.max_coord}


def shared_grid(
    *xyz_arrays: np.ndarray | None, cell_size: float = DEFAULT_CELL_SIZE, max_coord: int = DEFAULT_MAX_COORD
) -> GridSpec:
    """The grid whose origin is the minimum corner of the union of all given point sets."""
    mins = [np.asarray(a, np.float64).min(axis=0) for a in xyz_arrays if a is not None and len(a)]
    if not mins:
        raise ScanFormatError("empty_scan", "no points to put on a grid")
    origin = np.min(np.stack(mins), axis=0)
    return GridSpec(origin=tuple(float(v) for v in origin), cell_size=cell_size, max_coord=max_coord)


@dataclass
class Voxels:
    """One row per occupied cell, in lexicographic (x, y, z) order of ``coords``."""

    coords: np.ndarray  # [M, 3] int32 cell coordinates
    features: np.ndarray  # [M, C] float32, mean of the features of the cell's members
    counts: np.ndarray  # [M] int32 members per cell
    inverse: np.ndarray  # [N] int64 cell row of each input element
    grid: GridSpec

    def __len__(self) -> int:
        return int(self.coords.shape[0])

    def centers(self) -> np.ndarray:
        return self.grid.cell_centers(self.coords)


def cell_keys(cells, max_coord: int = DEFAULT_MAX_COORD):
    """A unique int64 per cell that sorts like lexicographic (x, y, z), for coordinates in [0, max_coord).

    ``cells`` [N, 3] is a numpy array or a torch tensor (the fused tokens' cells); the keys come back
    as the same kind, so the readers never import torch.
    """
    c = cells.astype(np.int64) if isinstance(cells, np.ndarray) else cells.long()
    return (c[:, 0] * max_coord + c[:, 1]) * max_coord + c[:, 2]


def keys_to_cells(keys: np.ndarray, max_coord: int = DEFAULT_MAX_COORD) -> np.ndarray:
    """Inverse of :func:`cell_keys`: int32 cell coordinates [M, 3]."""
    keys = np.asarray(keys, np.int64)
    z = keys % max_coord
    y = (keys // max_coord) % max_coord
    x = keys // (max_coord * max_coord)
    return np.stack([x, y, z], axis=1).astype(np.int32)


def voxelize(
    xyz: np.ndarray, features: np.ndarray, grid: GridSpec, max_cells: int | None = None
) -> Voxels:
    """Average ``features`` per occupied cell of ``grid``.

    ``max_cells`` bounds memory for hostile inputs: more occupied cells than that is an error
    (callers that want to downsample instead use :func:`subsample_voxels`).
    """
    xyz = np.asarray(xyz)
    features = np.asarray(features, np.float32)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or features.shape[0] != xyz.shape[0]:
        raise ValueError("xyz must be [N, 3] and features [N, C] with the same N")
    if xyz.shape[0] == 0:
        raise ScanFormatError("empty_scan", "no points to voxelize")
    cells = grid.to_cells(xyz)
    keys = cell_keys(cells, grid.max_coord)
    # no return_index: asking for first occurrences forces a stable (merge) sort, several times
    # slower than the default quicksort; cell coordinates are decoded from the keys instead
    unique_keys, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    if max_cells is not None and unique_keys.shape[0] > max_cells:
        raise ScanFormatError(
            "too_many_voxels",
            f"scan occupies {unique_keys.shape[0]} cells, more than the limit of {max_cells}",
            {"cells": int(unique_keys.shape[0]), "limit": max_cells},
        )
    inverse = inverse.reshape(-1).astype(np.int64, copy=False)
    sums = np.zeros((unique_keys.shape[0], features.shape[1]), np.float64)
    _segment_sum(sums, inverse, features)
    mean = (sums / counts[:, None]).astype(np.float32)
    return Voxels(coords=keys_to_cells(unique_keys, grid.max_coord), features=mean, counts=counts.astype(np.int32),
                  inverse=inverse, grid=grid)


def _segment_sum(out: np.ndarray, index: np.ndarray, values: np.ndarray) -> None:
    """out[index[i]] += values[i], column by column with bincount (faster than np.add.at, and than
    gathering the rows into sorted order for np.add.reduceat)."""
    for col in range(values.shape[1]):
        out[:, col] = np.bincount(index, weights=values[:, col], minlength=out.shape[0])


def subsample_voxels(voxels: Voxels, max_cells: int, seed: int = 0) -> Voxels:
    """Keep at most ``max_cells`` cells, chosen uniformly at random but reproducibly."""
    if len(voxels) <= max_cells:
        return voxels
    rng = np.random.default_rng(seed)
    keep = np.sort(rng.choice(len(voxels), size=max_cells, replace=False))
    remap = np.full(len(voxels), -1, np.int64)
    remap[keep] = np.arange(max_cells)
    return Voxels(
        coords=voxels.coords[keep],
        features=voxels.features[keep],
        counts=voxels.counts[keep],
        inverse=remap[voxels.inverse],
        grid=voxels.grid,
    )
