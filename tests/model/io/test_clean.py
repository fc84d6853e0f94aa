"""Cleaning: non-finite rows counted and dropped, downsampling to the point budget is reported."""

from __future__ import annotations

import numpy as np
import pytest

from graphwrit3r.model.io import ReadLimits, read_scan, write_gaussians_ply, write_point_cloud_ply
from graphwrit3r.model.io.clean import choose_cell_size, clean_scan, downsample


def test_non_finite_rows_dropped_and_counted(tmp_path, make_cloud):
    cloud = make_cloud(100, normals=True)
    cloud.xyz[[3, 10]] = np.nan
    cloud.xyz[20, 1] = np.inf
    cloud.normals[30, 0] = -np.inf
    write_point_cloud_ply(tmp_path / "a.ply", cloud, color_dtype="f4")
    back = read_scan(tmp_path / "a.ply")
    assert back.report.count == 100 and back.report.kept == 96
    assert back.report.dropped == {"non_finite": 4}
    keep = np.setdiff1d(np.arange(100), [3, 10, 20, 30])
    np.testing.assert_array_equal(back.xyz, cloud.xyz[keep])



def test_huge_finite_coordinates_are_kept(make_cloud):
    """Finite values whose sum overflows float32 fail the one-pass check; the exact mask keeps them all."""
    cloud = make_cloud(50)
    cloud.xyz[:, 0] = np.float32(3e38)
    back = clean_scan(cloud, 1_000_000)
    assert back.report.dropped == {} and back.report.kept == 50
    np.testing.assert_array_equal(back.xyz, cloud.xyz)

def test_splat_non_finite_attributes(tmp_path, make_splat):
    splat = make_splat(50)
    splat.scale[5, 0] = np.inf  # log(inf) = inf in the file, exp gives inf again
    splat.xyz[6, 2] = np.nan
    write_gaussians_ply(tmp_path / "g.ply", splat)
    back = read_scan(tmp_path / "g.ply")
    assert back.report.dropped["non_finite"] == 2 and len(back) == 48


@pytest.mark.parametrize("budget", [500, 2000])
def test_point_cloud_downsampled_to_budget(tmp_path, make_cloud, budget):
    cloud = make_cloud(6000, seed=4, normals=True)
    write_point_cloud_ply(tmp_path / "a.ply", cloud)
    back = read_scan(tmp_path / "a.ply", limits=ReadLimits(max_points=budget))
    assert 0.5 * budget < len(back) <= budget
    assert back.report.dropped["downsampled"] == 6000 - len(back)
    assert back.report.kept == len(back)
    # voxel means stay inside the original bounds and normals stay unit length (or zero)
    assert np.all(back.xyz.min(0) >= cloud.xyz.min(0) - 1e-5) and np.all(back.xyz.max(0) <= cloud.xyz.max(0) + 1e-5)
    norms = np.linalg.norm(back.normals, axis=1)
    assert np.all((np.abs(norms - 1) < 1e-4) | (norms == 0))


def test_splat_downsample_keeps_real_splats(make_splat):
    splat = make_splat(3000, seed=5)
    from graphwrit3r.model.io import ReadReport

    splat.report = ReadReport(format="test", count=3000, kept=3000)
    out = clean_scan(splat, max_points=400)
    assert len(out) <= 400 and out.report.dropped["downsampled"] == 3000 - len(out)
    # every kept splat is one of the originals (no averaging of rotations)
    rows = {tuple(r) for r in splat.xyz.tolist()}
    assert all(tuple(r) in rows for r in out.xyz.tolist())


def test_cell_size_search_is_tight(make_cloud):
    xyz = make_cloud(5000, seed=6).xyz
    cell = choose_cell_size(xyz, 1000)
    origin = xyz.astype(np.float64).min(0)
    n_at = len(np.unique(np.floor((xyz - origin) / cell), axis=0))
    n_finer = len(np.unique(np.floor((xyz - origin) / (cell / 1.05)), axis=0))
    assert n_at <= 1000 < n_finer


def test_under_budget_is_untouched(make_cloud):
    cloud = make_cloud(100)
    assert downsample(cloud, 100) is cloud
