"""IO benchmark: our binary PLY reader vs raw ``numpy.fromfile`` and ``plyfile``, and voxelisation.

Usage: ``python bench/bench_io.py [--points 2000000] [--repeats 3]``. Prints a table (ratios
against ``numpy.fromfile`` measured in the same run) and writes ``bench/results/bench_io.json``.
plyfile is GPL and used here only as a comparison point (dev dependency).
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
from pathlib import Path

import numpy as np
from timing import best_of

from graphwrit3r.model.io import PointCloud, read_point_cloud, write_point_cloud_ply
from graphwrit3r.model.io.ply_header import parse_ply_header
from graphwrit3r.model.io.voxelize import cell_keys, shared_grid, voxelize

RESULTS = Path(__file__).resolve().parent / "results" / "bench_io.json"


def _room_points(n: int, rng: np.random.Generator) -> PointCloud:
    """Points on the walls/floor of a 6 × 5 × 3 m room, as a scanner would produce."""
    xyz = rng.random((n, 3)) * np.array([6.0, 5.0, 3.0])
    face = rng.integers(0, 3, n)
    xyz[np.arange(n), face] = np.where(rng.random(n) < 0.5, 0.0, np.array([6.0, 5.0, 3.0])[face])
    return PointCloud(xyz=xyz.astype(np.float32), rgb=rng.random((n, 3)).astype(np.float32))


def _voxelize_with_unique(xyz: np.ndarray, feats: np.ndarray, grid) -> tuple[np.ndarray, np.ndarray]:
    """Baseline: the first implementation, np.unique with return_index (a stable merge sort) + bincount."""
    cells = grid.to_cells(xyz)
    keys = cell_keys(cells, grid.max_coord)
    _, first, inverse, counts = np.unique(keys, return_index=True, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.stack([np.bincount(inverse, weights=feats[:, c], minlength=counts.size)
                     for c in range(feats.shape[1])], axis=1)
    return cells[first], (sums / counts[:, None]).astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=2_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    cloud = _room_points(args.points, rng)
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.ply"
        write_point_cloud_ply(path, cloud)
        size = path.stat().st_size
        header = parse_ply_header(path.read_bytes()[:4096])
        dtype = header.elements[0].dtype(header.encoding)

        def raw_fromfile():
            return np.fromfile(path, dtype, count=args.points, offset=header.header_bytes)

        def fromfile_to_arrays():
            rows = raw_fromfile()
            xyz = np.stack([rows["x"], rows["y"], rows["z"]], axis=1)
            rgb = np.stack([rows["red"], rows["green"], rows["blue"]], axis=1).astype(np.float32) / 255.0
            return xyz, rgb

        def ours():
            return read_point_cloud(path)

        baseline = best_of(raw_fromfile, args.repeats)
        rows.append({"name": "numpy.fromfile (structured, no conversion)", "seconds": baseline})
        rows.append({"name": "numpy.fromfile + np.stack into same arrays",
                     "seconds": best_of(fromfile_to_arrays, args.repeats)})
        rows.append({"name": "graphwrit3r read_point_cloud", "seconds": best_of(ours, args.repeats)})
        try:
            import plyfile

            def with_plyfile():
                v = plyfile.PlyData.read(str(path))["vertex"]
                xyz = np.stack([v["x"], v["y"], v["z"]], axis=1)
                rgb = np.stack([v["red"], v["green"], v["blue"]], axis=1).astype(np.float32) / 255.0
                return xyz, rgb

            rows.append({"name": "plyfile into arrays", "seconds": best_of(with_plyfile, args.repeats)})
        except ImportError:
            rows.append({"name": "plyfile into arrays", "seconds": None, "note": "plyfile not installed"})
        check = ours()
        assert np.array_equal(check.xyz, cloud.xyz)
    grid = shared_grid(cloud.xyz)
    feats = np.concatenate([cloud.xyz, cloud.rgb], axis=1)
    vox_seconds = best_of(lambda: voxelize(cloud.xyz, feats, grid), args.repeats)
    unique_seconds = best_of(lambda: _voxelize_with_unique(cloud.xyz, feats, grid), args.repeats)
    n_cells = len(voxelize(cloud.xyz, feats, grid))

    print(f"binary PLY, {args.points:,} vertices (xyz float32 + rgb uchar), {size / 1e6:.1f} MB, best of {args.repeats}")
    print(f"{'reader':<46}{'seconds':>10}{'ratio vs fromfile':>20}")
    for row in rows:
        if row["seconds"] is None:
            print(f"{row['name']:<46}{'n/a':>10}")
            continue
        row["ratio_vs_fromfile"] = row["seconds"] / baseline
        print(f"{row['name']:<46}{row['seconds']:>10.4f}{row['ratio_vs_fromfile']:>20.2f}")
    pps = args.points / vox_seconds
    print(f"voxelize {args.points:,} points (2.5 cm grid, 6 features) -> {n_cells:,} cells")
    print(f"{'voxelizer':<46}{'seconds':>10}{'M points/s':>12}{'ratio vs unique':>18}")
    print(f"{'np.unique(return_index) + bincount (baseline)':<46}{unique_seconds:>10.3f}{args.points / unique_seconds / 1e6:>12.2f}"
          f"{1.0:>18.2f}")
    print(f"{'graphwrit3r voxelize':<46}{vox_seconds:>10.3f}{pps / 1e6:>12.2f}{vox_seconds / unique_seconds:>18.2f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "points": args.points, "file_bytes": size, "repeats": args.repeats, "readers": rows,
        "voxelize": {"seconds": vox_seconds, "points_per_second": pps, "cells": n_cells,
                     "baseline_unique_seconds": unique_seconds, "ratio_vs_unique": vox_seconds / unique_seconds},
        "machine": {"python": platform.python_version(), "numpy": np.__version__, "processor": platform.processor()},
    }, indent=2))


if __name__ == "__main__":
    main()
