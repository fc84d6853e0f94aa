"""Shared voxel grid: per-cell means and counts, inverse map, shared origin, subsampling."""

from __future__ import annotations

import numpy as np
import pytest

from graphwrit3r.model.io import ScanFormatError
from graphwrit3r.model.io.voxelize import (
    GridSpec,
    cell_keys,
    keys_to_cells,
    shared_grid,
    subsample_voxels,
    voxelize,
)


def _reference(xyz: np.ndarray, feats: np.ndarray, grid: GridSpec):
    """Straightforward dict-based voxel means, to compare the vectorised version against."""
    cells = np.floor((xyz.astype(np.float64) - np.asarray(grid.origin)) / grid.cell_size).astype(np.int64)
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(map(tuple, cells)):
        groups.setdefault(c, []).append(i)
    keys = sorted(groups)
    return keys, [feats[groups[k]].astype(np.float64).mean(0) for k in keys], [len(groups[k]) for k in keys]


def test_means_counts_inverse_match_reference():
    rng = np.random.default_rng(0)
    xyz = rng.random((3000, 3)).astype(np.float32) * 0.3
    feats = rng.random((3000, 5)).astype(np.float32)
    grid = shared_grid(xyz)
    vox = voxelize(xyz, feats, grid)
    keys, means, counts = _reference(xyz, feats, grid)
    assert [tuple(c) for c in vox.coords.tolist()] == keys  # lexicographic order
    np.testing.assert_allclose(vox.features, np.array(means), rtol=1e-6)
    np.testing.assert_array_equal(vox.counts, counts)
    assert vox.counts.sum() == 3000
    np.testing.assert_array_equal(vox.coords[vox.inverse], grid.to_cells(xyz))
    assert np.all(np.diff(cell_keys(vox.coords)) > 0)


def test_cell_centers_contain_their_points():
    rng = np.random.default_rng(1)
    xyz = rng.random((500, 3)) * 2
    grid = shared_grid(xyz)
    vox = voxelize(xyz, np.zeros((500, 0)), grid)
    assert np.all(np.abs(vox.centers()[vox.inverse] - xyz) <= grid.cell_size / 2 + 1e-9)


def test_shared_origin_aligns_two_modalities():
    rng = np.random.default_rng(2)
    a = rng.random((400, 3)) + 1.0
    b = rng.random((300, 3)) - 0.5
    grid = shared_grid(a, None, b)
    np.testing.assert_allclose(grid.origin, np.minimum(a.min(0), b.min(0)))
    va = voxelize(a, np.ones((400, 1)), grid)
    vb = voxelize(b, np.ones((300, 1)), grid)
    # a point present in both sets lands in the same cell in both voxelisations
    both = np.concatenate([a[:1], b[:1]])
    vab = voxelize(both, np.ones((2, 1)), grid)
    assert set(map(tuple, vab.coords.tolist())) <= set(map(tuple, va.coords.tolist())) | set(
        map(tuple, vb.coords.tolist()))


def test_errors():
    grid = GridSpec(origin=(0.0, 0.0, 0.0), cell_size=0.025, max_coord=1280)
    with pytest.raises(ScanFormatError) as err:
        voxelize(np.array([[40.0, 0, 0]]), np.zeros((1, 1)), grid)
    assert err.value.code == "scene_too_large"
    with pytest.raises(ScanFormatError) as err:
        voxelize(np.random.default_rng(0).random((100, 3)), np.zeros((100, 1)), grid, max_cells=5)
    assert err.value.code == "too_many_voxels"
    with pytest.raises(ScanFormatError):
        voxelize(np.zeros((0, 3)), np.zeros((0, 2)), grid)
    with pytest.raises(ScanFormatError):
        shared_grid(None, np.zeros((0, 3)))
    with pytest.raises(ValueError):
        voxelize(np.zeros((4, 2)), np.zeros((4, 1)), grid)


def test_subsample_is_deterministic_and_consistent():
    rng = np.random.default_rng(3)
    xyz = rng.random((2000, 3))
    vox = voxelize(xyz, rng.random((2000, 2)), shared_grid(xyz, cell_size=0.05))
    a = subsample_voxels(vox, 100, seed=7)
    b = subsample_voxels(vox, 100, seed=7)
    c = subsample_voxels(vox, 100, seed=8)
    assert len(a) == 100
    np.testing.assert_array_equal(a.coords, b.coords)
    assert not np.array_equal(a.coords, c.coords)
    kept = a.inverse >= 0
    np.testing.assert_array_equal(a.coords[a.inverse[kept]], vox.coords[vox.inverse[kept]])
    assert subsample_voxels(vox, len(vox) + 1) is vox


def test_keys_round_trip_to_cells():
    cells = np.random.default_rng(4).integers(0, 1280, (1000, 3)).astype(np.int32)
    np.testing.assert_array_equal(keys_to_cells(cell_keys(cells)), cells)
    np.testing.assert_array_equal(keys_to_cells(cell_keys(cells, 5000), 5000), cells)
