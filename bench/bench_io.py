"""IO benchmark: our binary PLY reader vs raw ``numpy.fromfile`` and ``plyfile``, and voxelisation.

Usage: ``python bench/bench_io.py [--points 2000000] [--repeats 5] [--no-voxelize]``. Prints a table per layout
(xyz float + rgb uchar, and an INRIA 3DGS PLY), ratios against ``numpy.fromfile`` measured in the
same turned rounds (best against best, and the median of the per-round ratios), and writes
``bench/results/bench_io.json``. The point-cloud table also times the reader followed by the first
read of ``rgb`` (``PointCloud`` holds 8-bit colours as the file's bytes and converts them then), and
memory-map block copies of xyz and the 3-byte colours as a reference. Both tables time the
previous memory-mapped reader (whole-array converters) in the same rounds as the baseline.
plyfile is GPL and used here only as a comparison point (dev dependency).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
from timing import best_of_turned, turned_times

from graphwrit3r.model.io import (
    GaussianSplat,
    PointCloud,
    read_scan,
    write_gaussians_ply,
    write_point_cloud_ply,
)
from graphwrit3r.model.io.clean import clean_scan
from graphwrit3r.model.io.limits import DEFAULT_LIMITS
from graphwrit3r.model.io.ply_body import read_binary_elements
from graphwrit3r.model.io.ply_header import parse_ply_header
from graphwrit3r.model.io.ply_scan import (
    FORMAT_PLY_3DGS,
    classify_ply,
    count_sh_rest,
    gaussians_from_3dgs,
    point_cloud_from_vertex,
)
from graphwrit3r.model.io.voxelize import cell_keys, shared_grid, voxelize

CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}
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


def _room_splats(cloud: PointCloud, rng: np.random.Generator) -> GaussianSplat:
    n = len(cloud)
    quat = rng.normal(size=(n, 4)).astype(np.float32)
    return GaussianSplat(xyz=cloud.xyz, rgb=cloud.rgb, opacity=rng.random(n).astype(np.float32),
                         scale=(rng.random((n, 3)) * 0.05 + 0.005).astype(np.float32),
                         quat=quat / np.linalg.norm(quat, axis=1, keepdims=True))


def _opaque_block(rows: np.ndarray, first: str, count: int, dtype) -> np.ndarray:
    """[N, count] copy of ``count`` adjacent fields from ``first`` on, as one opaque field (the reader's fast path)."""
    start = rows.dtype.fields[first][1]
    width = count * np.dtype(dtype).itemsize
    opaque = np.dtype({"names": ["b"], "formats": [f"V{width}"], "offsets": [start], "itemsize": rows.itemsize})
    return rows.view(opaque)["b"].copy().view(dtype).reshape(rows.shape[0], count)


def _read_mapped(path: Path):
    """read_scan as it was before the chunked path: memory-mapped rows, whole-array converters, cleaning."""
    size = path.stat().st_size
    header = parse_ply_header(path.read_bytes()[:4096])
    rows = read_binary_elements(path, header, {"vertex"}, size)["vertex"]
    if classify_ply(header) == FORMAT_PLY_3DGS:
        scan = gaussians_from_3dgs(rows, count_sh_rest(header))
    else:
        scan = point_cloud_from_vertex(rows)
    return clean_scan(scan, DEFAULT_LIMITS.max_points)


def _reader_rows(path: Path, points: int, rounds: int, with_uint8_floor: bool,
                 clock=time.perf_counter) -> tuple[list[dict], float]:
    """Readers of one PLY, best of ``rounds`` turned rounds; the rows and ``numpy.fromfile``'s seconds."""
    header = parse_ply_header(path.read_bytes()[:4096])
    dtype = header.elements[0].dtype(header.encoding)

    def raw_fromfile():
        return np.fromfile(path, dtype, count=points, offset=header.header_bytes)

    runs = {"numpy.fromfile (structured, no conversion)": raw_fromfile,
            "graphwrit3r read_scan": lambda: read_scan(path),
            "memory-map reader (previous path, baseline)": lambda: _read_mapped(path)}
    if with_uint8_floor:
        # 8-bit colours become float32 on first read: what a consumer that reads them pays
        runs["read_scan + first .rgb read (float colours)"] = lambda: read_scan(path).rgb
        def fromfile_to_arrays():
            rows = raw_fromfile()
            xyz = np.stack([rows["x"], rows["y"], rows["z"]], axis=1)
            rgb = np.stack([rows["red"], rows["green"], rows["blue"]], axis=1).astype(np.float32) / 255.0
            return xyz, rgb

        def uint8_floor():
            """The reader's memory map and block copies, colours left as uint8: what a uint8 carrier could reach."""
            rows = np.asarray(np.memmap(path, dtype, mode="r", offset=header.header_bytes, shape=(points,)))
            xyz = _opaque_block(rows, "x", 3, np.float32)
            return xyz, _opaque_block(rows, "red", 3, np.uint8), bool(np.isfinite(np.add.reduce(xyz, axis=None)))

        runs["numpy.fromfile + np.stack into same arrays"] = fromfile_to_arrays
        runs["memory map + blocks, rgb kept uint8 (floor)"] = uint8_floor
        try:
            import plyfile

            def with_plyfile():
                v = plyfile.PlyData.read(str(path))["vertex"]
                xyz = np.stack([v["x"], v["y"], v["z"]], axis=1)
                rgb = np.stack([v["red"], v["green"], v["blue"]], axis=1).astype(np.float32) / 255.0
                return xyz, rgb

            runs["plyfile into arrays"] = with_plyfile
        except ImportError:
            pass
    times, _ = turned_times(runs, rounds, clock)
    fromfile = np.array(times["numpy.fromfile (structured, no conversion)"])
    baseline = float(fromfile.min())
    # the median of per-round ratios: each ratio compares two runs made back to back under one load
    return [{"name": name, "seconds": min(seconds), "ratio_vs_fromfile": min(seconds) / baseline,
             "median_round_ratio": float(np.median(np.array(seconds) / fromfile))}
            for name, seconds in times.items()], baseline


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=2_000_000)
    parser.add_argument("--repeats", type=int, default=5, help="turned rounds (best of, and median of per-round ratios)")
    parser.add_argument("--clock", choices=CLOCKS, default="wall",
                        help="wall-clock seconds, or the process's CPU seconds (steadier on a loaded machine)")
    parser.add_argument("--no-voxelize", action="store_true", help="time the PLY readers only")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    cloud = _room_points(args.points, rng)
    tables: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.ply"
        write_point_cloud_ply(path, cloud)
        rows, _ = _reader_rows(path, args.points, args.repeats, with_uint8_floor=True, clock=CLOCKS[args.clock])
        tables["point_cloud"] = {"file_bytes": path.stat().st_size, "readers": rows}
        assert np.array_equal(read_scan(path).xyz, cloud.xyz)
        splat_path = Path(tmp) / "bench_3dgs.ply"
        write_gaussians_ply(splat_path, _room_splats(cloud, rng))
        rows, _ = _reader_rows(splat_path, args.points, args.repeats, with_uint8_floor=False,
                               clock=CLOCKS[args.clock])
        tables["3dgs"] = {"file_bytes": splat_path.stat().st_size, "readers": rows}
    load = os.getloadavg()[0]
    voxel = None if args.no_voxelize else _voxelize_table(cloud, args.points, args.repeats)

    for kind, title in (("point_cloud", "xyz float32 + rgb uchar"), ("3dgs", "INRIA 3DGS, 17 float32 properties")):
        table = tables[kind]
        print(f"binary PLY, {args.points:,} vertices ({title}), {table['file_bytes'] / 1e6:.1f} MB, "
              f"best of {args.repeats} turned rounds, {args.clock} clock, load average {load:.1f}")
        print(f"{'reader':<46}{'best s':>10}{'best/best':>12}{'median of round ratios':>24}")
        for row in table["readers"]:
            print(f"{row['name']:<46}{row['seconds']:>10.4f}{row['ratio_vs_fromfile']:>12.2f}"
                  f"{row['median_round_ratio']:>24.2f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "points": args.points, "repeats": args.repeats, "clock": args.clock, "load_average": load, "ply": tables, "voxelize": voxel,
        "machine": {"python": platform.python_version(), "numpy": np.__version__, "processor": platform.processor()},
    }, indent=2))


def _voxelize_table(cloud: PointCloud, points: int, repeats: int) -> dict:
    """Our voxelizer against the np.unique baseline, best of turned rounds; printed and returned."""
    grid = shared_grid(cloud.xyz)
    feats = np.concatenate([cloud.xyz, cloud.rgb], axis=1)
    vox_best, _ = best_of_turned({"ours": lambda: voxelize(cloud.xyz, feats, grid),
                                  "unique": lambda: _voxelize_with_unique(cloud.xyz, feats, grid)}, repeats)
    vox_seconds, unique_seconds = vox_best["ours"], vox_best["unique"]
    n_cells = len(voxelize(cloud.xyz, feats, grid))
    pps = points / vox_seconds
    print(f"voxelize {points:,} points (2.5 cm grid, 6 features) -> {n_cells:,} cells")
    print(f"{'voxelizer':<46}{'seconds':>10}{'M points/s':>12}{'ratio vs unique':>18}")
    print(f"{'np.unique(return_index) + bincount (baseline)':<46}{unique_seconds:>10.3f}{points / unique_seconds / 1e6:>12.2f}"
          f"{1.0:>18.2f}")
    print(f"{'graphwrit3r voxelize':<46}{vox_seconds:>10.3f}{pps / 1e6:>12.2f}{vox_seconds / unique_seconds:>18.2f}")
    return {"seconds": vox_seconds, "points_per_second": pps, "cells": n_cells,
            "baseline_unique_seconds": unique_seconds, "ratio_vs_unique": vox_seconds / unique_seconds}


if __name__ == "__main__":
    main()
