"""Partitioned decoding of whole floors: time and peak memory against the number of rooms.

Usage: ``python bench/bench_building.py [--rooms 1 2 4 8] [--model DIR] [--big-points 10000000]``.

Each case runs in a fresh process (so peak RSS is its own): generate an apartment with that many
v3 rooms (``model/synth/apartment.py``; one room is a two-room apartment's first room alone),
then time ``GraphWriter.generate(partition="rooms")`` and read the process's peak RSS growth over
the decode (``/proc/self/clear_refs`` resets the high-water mark after generating). The baseline is
the one-room case measured in the same run; the table prints each case's ratio to it and the
cost per added room. By default the writer is the tiny random checkpoint with a fixed token budget
(``model/checkpoint/factory.py``), so the numbers measure the partition, cropping, voxelizing and encoding
that grow with the floor; ``--model`` runs a real checkpoint.

``--big-points`` adds one scan of that many points (the 8-room apartment's samples repeated with
3 mm jitter), written to a binary PLY and read back by the reader first (read time and memory
reported; ``max_points`` raised so every point reaches the writer, where the server's default would
voxel-downsample past 5 M), to show the floor completes within bounded memory: regions are cropped and
decoded ``batch_regions`` at a time and the writer caps voxels per region.
Writes ``bench/results/bench_building.json``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing as mp
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results" / "bench_building.json"
OPTIONS = {"partition": "rooms", "max_objects": 8, "max_relationships": 0, "max_new_tokens": 128, "temperature": 1.0,
           "seed": 0}


def _rss_mb(field: str) -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field):
            return int(line.split()[1]) / 1024
    return float("nan")


def _reset_peak() -> None:
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")


def _case(rooms: int, model: str | None, big_points: int, out: mp.Queue) -> None:
    import torch

    from graphwrit3r.model import GraphWriter
    from graphwrit3r.model.checkpoint.factory import make_random_checkpoint
    from graphwrit3r.model.io.types import PointCloud
    from graphwrit3r.model.synth.apartment import generate_apartment

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(model) if model else make_random_checkpoint(Path(tmp) / "tiny", seed=0)
        writer = GraphWriter.from_pretrained(path, device="cpu")
        apt = generate_apartment(7, rooms=max(rooms, 2))
        cloud = apt.point_cloud
        if rooms == 1:
            keep = apt.point_room_ids == 0
            cloud = PointCloud(xyz=cloud.xyz[keep], rgb=cloud.rgb[keep])
        area = apt.area_m2 if rooms > 1 else _area(apt.graph.rooms[0].polygon)
        record = {"rooms": rooms, "points": len(cloud), "area_m2": area}
        if big_points:
            cloud, read = _big_scan(cloud, big_points, Path(tmp))
            record |= {"points": len(cloud), "read": read}
        warm = np.random.default_rng(0).integers(0, len(cloud), 20_000)
        writer.generate(point_cloud=PointCloud(xyz=cloud.xyz[warm], rgb=cloud.rgb[warm]), options=OPTIONS)  # lazy inits
        rss_before = _rss_mb("VmRSS")
        _reset_peak()
        started = time.perf_counter()
        graph = writer.generate(point_cloud=cloud, options=OPTIONS)
        record |= {
            "seconds": time.perf_counter() - started,
            "peak_rss_growth_mb": _rss_mb("VmHWM") - rss_before,
            "rss_before_mb": rss_before,
            "regions": len(graph.rooms),
            "timings_ms": graph.timings_ms,
        }
    out.put(record)


def _area(polygon) -> float:
    p = np.asarray(polygon)
    return 0.5 * abs(float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1))))


def _big_scan(cloud, count: int, folder: Path):
    """``count`` points resampled from ``cloud`` (3 mm jitter), through a PLY file and the reader."""
    from graphwrit3r.model.io import write_point_cloud_ply
    from graphwrit3r.model.io.limits import ReadLimits
    from graphwrit3r.model.io.read import read_scan
    from graphwrit3r.model.io.types import PointCloud

    rng = np.random.default_rng(0)
    pick = rng.integers(0, len(cloud), count)
    xyz = cloud.xyz[pick] + rng.normal(0, 0.003, (count, 3)).astype(np.float32)
    big = PointCloud(xyz=xyz, rgb=cloud.rgb[pick])
    path = folder / "big.ply"
    write_point_cloud_ply(path, big)
    del big, xyz, pick
    rss_before = _rss_mb("VmRSS")
    _reset_peak()
    started = time.perf_counter()
    scan = read_scan(path, limits=ReadLimits(max_points=count + 1))  # all of them reach the writer
    read = {"seconds": time.perf_counter() - started, "peak_rss_growth_mb": _rss_mb("VmHWM") - rss_before,
            "file_mb": path.stat().st_size / 2**20, "kept": len(scan)}
    path.unlink()
    return scan, read


def run_case(rooms: int, model: str | None, big_points: int = 0) -> dict:
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    proc = ctx.Process(target=_case, args=(rooms, model, big_points, out))
    proc.start()
    record = out.get()
    proc.join()
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--model", default=None)
    parser.add_argument("--big-points", type=int, default=0, help="also decode one scan of this many points (8 rooms)")
    args = parser.parse_args()
    records = []
    for rooms in args.rooms:
        record = run_case(rooms, args.model)
        records.append(record)
        print(json.dumps({k: v for k, v in record.items() if k != "timings_ms"}), flush=True)
    base = records[0]
    print(f"\n{'rooms':>5} {'points':>9} {'m2':>6} {'regions':>7} {'s':>8} {'x base':>7} {'s/room':>7} {'us/pt':>6} "
          f"{'peak MB':>8} {'x base':>7}")
    for r in records:
        per_room = (r["seconds"] - base["seconds"]) / (r["rooms"] - base["rooms"]) if r["rooms"] != base["rooms"] else float("nan")
        print(f"{r['rooms']:>5} {r['points']:>9} {r['area_m2']:>6.0f} {r['regions']:>7} {r['seconds']:>8.2f} "
              f"{r['seconds'] / base['seconds']:>7.2f} {per_room:>7.2f} {1e6 * r['seconds'] / r['points']:>6.1f} "
              f"{r['peak_rss_growth_mb']:>8.0f} {r['peak_rss_growth_mb'] / max(base['peak_rss_growth_mb'], 1):>7.2f}")
    big = None
    if args.big_points:
        big = run_case(8, args.model, args.big_points)
        print(json.dumps({k: v for k, v in big.items() if k != "timings_ms"}), flush=True)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"machine": platform.platform(), "cases": records, "big_scan": big}, indent=1) + "\n")


if __name__ == "__main__":
    main()
