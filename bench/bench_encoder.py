"""Encoder benchmark: voxels/s of the Sonata encoders, peak memory, sparse conv vs dense conv3d.

Usage: ``python bench/bench_encoder.py [--voxels 100000] [--train-voxels 25000] [--repeats 3]
[--skip-full] [--device auto|cpu|cuda] [--threads 2]``. ``auto`` runs on CUDA when available, else CPU. Prints a table
with ratios against a baseline measured in the same run and writes ``bench/results/bench_encoder.json``.

* encoder rows: forward (no grad) of the ``default`` preset in fp32 and bf16 autocast, and
  forward+backward at the training size; then the ``spatiallm-1.1`` preset once per dtype (slow on CPU).
  Ratios are against the default preset's fp32 forward.
* conv rows: one 3×3×3 submanifold conv on the occupied cells vs ``F.conv3d`` on the dense bounding
  volume of the same scene (same weights; outputs compared at the occupied cells). Ratio against conv3d.
* peak memory: CUDA ``max_memory_allocated``; on CPU the peak resident-set growth over the call,
  sampled every 2 ms from /proc/self/statm.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from graphwrit3r.model.encoders import build_point_encoder
from graphwrit3r.model.encoders.sparse_conv import SubMConv3d, build_neighbour_table

RESULTS = Path(__file__).resolve().parent / "results" / "bench_encoder.json"
CELL = 0.025


def room_voxels(n: int, seed: int = 0) -> np.ndarray:
    """Exactly ``n`` unique cells on a room's floor, walls and box tops and sides (2.5 cm grid)."""
    rng = np.random.default_rng(seed)
    # a 5 × 4 × 2.6 m room with six boxes (~150k surface cells), uniformly subsampled to n cells
    # as the voxelizer's subsample_voxels does; scaled up (area grows with scale²) when n is larger
    area = 5.0 * 4.0 + 2 * (5.0 + 4.0) * 2.6 + 6 * (1.2 * 0.8 + 2 * (1.2 + 0.8) * 0.7)
    s = max(1.0, float(np.sqrt(1.3 * n * CELL * CELL / area)))
    w, d, h = 5.0 * s, 4.0 * s, 2.6 * s
    surfaces = [((0, 0, 0), (w, d, 0)), ((0, 0, 0), (w, 0, h)), ((0, d, 0), (w, d, h)),
                ((0, 0, 0), (0, d, h)), ((w, 0, 0), (w, d, h))]
    bw, bd = 1.2 * s, 0.8 * s
    for _ in range(6):  # boxes: top and four sides
        x, y = rng.uniform(0.05 * w, 0.95 * w - bw), rng.uniform(0.05 * d, 0.95 * d - bd)
        bh = rng.uniform(0.4, 1.0) * s
        surfaces += [((x, y, bh), (x + bw, y + bd, bh)), ((x, y, 0), (x + bw, y, bh)),
                     ((x, y + bd, 0), (x + bw, y + bd, bh)), ((x, y, 0), (x, y + bd, bh)),
                     ((x + bw, y, 0), (x + bw, y + bd, bh))]
    cells = []
    for lo, hi in surfaces:
        lo_c, hi_c = np.floor(np.array(lo) / CELL).astype(int), np.floor(np.array(hi) / CELL).astype(int)
        axes = [np.arange(a, b + 1) for a, b in zip(lo_c, hi_c, strict=True)]
        cells.append(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3))
    cells = np.unique(np.concatenate(cells), axis=0)
    cells -= cells.min(0)
    if len(cells) < n:
        raise RuntimeError(f"room too small: {len(cells)} < {n}")
    return cells[np.sort(rng.choice(len(cells), n, replace=False))]


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def measure(fn: Callable[[], object], device: torch.device, repeats: int) -> tuple[float, float, float]:
    """(best wall seconds, process CPU seconds of that run, peak extra memory in MiB) of ``fn``.

    CPU seconds are reported because the shared CI/dev machines are often oversubscribed: wall time
    then measures the neighbours, CPU time still measures the work.
    """
    times, cpu_times, peak = [], [], 0
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.reset_peak_memory_stats()
            base = torch.cuda.memory_allocated()
        else:
            base, stop, top = _rss_bytes(), threading.Event(), [0]

            def sample(stop=stop, top=top) -> None:
                while not stop.is_set():
                    top[0] = max(top[0], _rss_bytes())
                    time.sleep(0.002)

            sampler = threading.Thread(target=sample, daemon=True)
            sampler.start()
        _sync(device)
        start, cpu_start = time.perf_counter(), time.process_time()
        fn()
        _sync(device)
        times.append(time.perf_counter() - start)
        cpu_times.append(time.process_time() - cpu_start)
        if device.type == "cuda":
            peak = max(peak, torch.cuda.max_memory_allocated() - base)
        else:
            stop.set()
            sampler.join()
            peak = max(peak, max(top[0], _rss_bytes()) - base)
    best = min(range(len(times)), key=times.__getitem__)
    return times[best], cpu_times[best], peak / 2**20


def encoder_rows(args, device: torch.device) -> list[dict]:
    rows = []
    scenes = {n: torch.from_numpy(room_voxels(n)).to(device) for n in {args.voxels, args.train_voxels}}
    feats = {n: torch.rand(n, 6, device=device) * 2 - 1 for n in scenes}
    autocast_dtype = torch.bfloat16

    def forward(enc, n, dtype):
        def call():
            with torch.no_grad(), torch.autocast(device.type, dtype=autocast_dtype, enabled=dtype != "fp32"):
                return enc(scenes[n], feats[n])
        return call

    def train_step(enc, n):
        def call():
            enc.zero_grad(set_to_none=True)
            enc(scenes[n], feats[n]).tokens.square().mean().backward()
        return call

    torch.manual_seed(0)
    small = build_point_encoder("default").to(device)
    plan = [("default", small, args.voxels, "fp32", "forward", args.repeats),
            ("default", small, args.voxels, "bf16", "forward", args.repeats),
            ("default", small, args.train_voxels, "fp32", "forward+backward", args.repeats),
            ("default", small, args.voxels, "fp32", "forward+backward", args.repeats)]
    if not args.skip_full:
        full = build_point_encoder("spatiallm-1.1").to(device).eval()
        plan += [("spatiallm-1.1", full, args.voxels, "fp32", "forward", 1),
                 ("spatiallm-1.1", full, args.voxels, "bf16", "forward", 1)]
    forward(small, args.train_voxels, "fp32")()  # warm-up
    for preset, enc, n, dtype, mode, repeats in plan:
        fn = forward(enc, n, dtype) if mode == "forward" else train_step(enc, n)
        seconds, cpu_s, mib = measure(fn, device, repeats)
        tokens = len(torch.unique(scenes[n] // 16, dim=0))
        rows.append({"kind": "encoder", "preset": preset, "mode": mode, "dtype": dtype, "voxels": n,
                     "tokens": tokens, "seconds": seconds, "cpu_seconds": cpu_s, "voxels_per_s": n / seconds,
                     "peak_mib": mib})
    return rows


def conv_rows(args, device: torch.device) -> list[dict]:
    torch.manual_seed(0)
    grid = torch.from_numpy(room_voxels(args.conv_voxels, seed=1)).to(device)
    c = args.conv_channels
    feat = torch.randn(len(grid), c, device=device)
    conv = SubMConv3d(c, c).to(device)
    size = (grid.max(0).values + 1).tolist()
    volume = torch.zeros(1, c, *size, device=device)
    volume[0, :, grid[:, 0], grid[:, 1], grid[:, 2]] = feat.T
    weight = conv.weight.detach().permute(0, 4, 1, 2, 3).contiguous()
    batch = torch.zeros(len(grid), dtype=torch.long, device=device)
    with torch.no_grad():
        table = build_neighbour_table(grid, batch)
        sparse_out = conv(feat, table)
        dense_out = F.conv3d(volume, weight, conv.bias, padding=1)[0, :, grid[:, 0], grid[:, 1], grid[:, 2]].T
        max_err = float((sparse_out - dense_out).abs().max())

        def dense():
            return F.conv3d(volume, weight, conv.bias, padding=1)

        def sparse_with_table():
            return conv(feat, build_neighbour_table(grid, batch))

        def sparse_reuse():
            return conv(feat, table)

        def sparse_reuse_autograd():
            """The path training takes: tap products concatenated (inference writes them into one tensor)."""
            with torch.enable_grad():
                return conv(feat, table)

        rows = []
        for name, fn in (("dense conv3d (bounding volume)", dense),
                         ("sparse conv + neighbour table", sparse_with_table),
                         ("sparse conv, table reused", sparse_reuse),
                         ("sparse conv, table reused, autograd on", sparse_reuse_autograd)):
            seconds, cpu_s, mib = measure(fn, device, args.repeats)
            rows.append({"kind": "conv", "name": name, "voxels": len(grid), "dense_cells": int(np.prod(size)),
                         "channels": c, "seconds": seconds, "cpu_seconds": cpu_s, "peak_mib": mib,
                         "max_abs_err_vs_dense": max_err})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--voxels", type=int, default=100_000)
    parser.add_argument("--train-voxels", type=int, default=25_000)
    parser.add_argument("--conv-voxels", type=int, default=25_000)
    parser.add_argument("--conv-channels", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2, help="CPU threads (torch.set_num_threads)")
    parser.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    parser.add_argument("--skip-full", action="store_true", help="skip the slow spatiallm-1.1 rows")
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    auto = "cuda" if torch.cuda.is_available() else "cpu"
    device = torch.device(auto if args.device == "auto" else args.device)
    rows = encoder_rows(args, device) + conv_rows(args, device)

    base_enc = rows[0]["seconds"]
    base_conv = next(r["seconds"] for r in rows if r["kind"] == "conv")
    print(f"device={device} threads={args.threads} torch={torch.__version__}")
    print(f"{'preset':14} {'mode':17} {'dtype':5} {'voxels':>7} {'tokens':>6} {'s':>8} {'cpu s':>8} "
          f"{'vox/s':>10} {'peak MiB':>9} {'ratio':>7}")
    for r in rows:
        if r["kind"] == "encoder":
            r["ratio_vs_default_fp32_forward"] = r["seconds"] / base_enc
            print(f"{r['preset']:14} {r['mode']:17} {r['dtype']:5} {r['voxels']:7d} {r['tokens']:6d} "
                  f"{r['seconds']:8.3f} {r['cpu_seconds']:8.3f} {r['voxels_per_s']:10.0f} {r['peak_mib']:9.1f} "
                  f"{r['ratio_vs_default_fp32_forward']:7.2f}")
    print(f"\n{'conv (3x3x3, C=' + str(args.conv_channels) + ')':34} {'voxels':>7} {'dense cells':>11} {'s':>8} "
          f"{'cpu s':>8} {'peak MiB':>9} {'ratio':>7}")
    for r in rows:
        if r["kind"] == "conv":
            r["ratio_vs_dense"] = r["seconds"] / base_conv
            print(f"{r['name']:34} {r['voxels']:7d} {r['dense_cells']:11d} {r['seconds']:8.4f} "
                  f"{r['cpu_seconds']:8.4f} {r['peak_mib']:9.1f} {r['ratio_vs_dense']:7.4f}")
    print(f"sparse vs dense max abs error at occupied cells: {rows[-1]['max_abs_err_vs_dense']:.2e}")
    args.output.parent.mkdir(parents=True, exist_ok=True)
    meta = {"device": str(device), "device_name": torch.cuda.get_device_name() if device.type == "cuda" else
            platform.processor() or platform.machine(), "threads": args.threads, "torch": torch.__version__,
            "python": platform.python_version(), "load_average_1min": os.getloadavg()[0],
            "args": {k: str(v) for k, v in vars(args).items()}}
    args.output.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
