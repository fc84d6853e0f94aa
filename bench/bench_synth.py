"""Time ``generate_scene`` (and its stages) on one core; table + bench/results/bench_synth.json.

The baseline, measured in the same run, is a fixed numpy workload (``numpy_reference``:
sin/cos and gathers over 1M float64 values), so the ratios stay comparable on loaded or
different machines. The same seeds are then generated with the v3 preset
(``SynthConfig.preset("v3")``), so the v3/v2 time ratio comes from one run.
Run: ``OMP_NUM_THREADS=1 python bench/bench_synth.py [--scenes 20]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed  # noqa: E402
from graphwrit3r.model.synth import scene as scene_module  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "bench_synth.json"


def numpy_reference() -> None:
    x = np.random.default_rng(0).random(1_000_000)
    idx = np.random.default_rng(1).integers(0, x.size, x.size)
    _ = (np.sin(x) * np.cos(x))[idx].sum()


def _time(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * 1000)
    return out


def _cpu_time(fn, repeats: int) -> list[float]:
    """CPU time of this process (ms): on a shared, loaded machine it excludes waiting for a core."""
    out = []
    for _ in range(repeats):
        t = time.process_time()
        fn()
        out.append((time.process_time() - t) * 1000)
    return out


def _stage_times(seeds: list[int], cfg: SynthConfig) -> dict[str, float]:
    """Median ms of the sampling stages, by wrapping the two scan builders."""
    spent: dict[str, list[float]] = {"point_cloud": [], "gaussians": []}
    originals = {"point_cloud": scene_module.make_point_cloud, "gaussians": scene_module.make_gaussians}

    def wrap(name):
        def timed(*a, **k):
            t = time.perf_counter()
            r = originals[name](*a, **k)
            spent[name].append((time.perf_counter() - t) * 1000)
            return r
        return timed

    scene_module.make_point_cloud, scene_module.make_gaussians = wrap("point_cloud"), wrap("gaussians")
    try:
        for s in seeds:
            generate_scene(s, cfg)
    finally:
        scene_module.make_point_cloud, scene_module.make_gaussians = originals["point_cloud"], originals["gaussians"]
    return {k: statistics.median(v) for k, v in spent.items()}


def _v3_against_v2(seeds: list[int]) -> dict[str, float]:
    """Median wall and CPU ms per scene, v2 defaults and the v3 preset interleaved seed by seed (same load)."""
    times: dict[str, list[float]] = {"v2": [], "v3": [], "v2_cpu": [], "v3_cpu": []}
    for s in seeds:
        for name in ("v2", "v3"):
            cfg = SynthConfig.preset(name)
            t, c = time.perf_counter(), time.process_time()
            generate_scene(s, cfg)
            times[name].append((time.perf_counter() - t) * 1000)
            times[f"{name}_cpu"].append((time.process_time() - c) * 1000)
    med = {k: statistics.median(v) for k, v in times.items()}
    return {"v2_ms": med["v2"], "v3_ms": med["v3"], "ratio": med["v3"] / med["v2"], "v2_cpu_ms": med["v2_cpu"],
            "v3_cpu_ms": med["v3_cpu"], "cpu_ratio": med["v3_cpu"] / med["v2_cpu"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=20)
    args = parser.parse_args()
    cfg = SynthConfig()
    seeds = [scene_seed("train", 10_000 + i) for i in range(args.scenes)]
    generate_scene(seeds[0], cfg)  # warm-up (imports, caches)
    reference = statistics.median(_time(numpy_reference, 5))
    reference_cpu = statistics.median(_cpu_time(numpy_reference, 5))
    per_scene, per_scene_cpu, objects, relations, points, splats = [], [], [], [], [], []
    for s in seeds:
        t, c = time.perf_counter(), time.process_time()
        scene = generate_scene(s, cfg)
        per_scene.append((time.perf_counter() - t) * 1000)
        per_scene_cpu.append((time.process_time() - c) * 1000)
        objects.append(len(scene.graph.objects))
        relations.append(len(scene.graph.relationships))
        points.append(len(scene.point_cloud))
        splats.append(len(scene.gaussians))
    stages = _stage_times(seeds[: max(1, args.scenes // 2)], cfg)
    reference_after = statistics.median(_time(numpy_reference, 5))
    median = statistics.median(per_scene)
    median_cpu = statistics.median(per_scene_cpu)
    rows = [
        ("numpy_reference (baseline)", reference, 1.0),
        ("generate_scene, median", median, median / reference),
        ("generate_scene, p90", float(np.percentile(per_scene, 90)), float(np.percentile(per_scene, 90)) / reference),
        ("  of which point cloud", stages["point_cloud"], stages["point_cloud"] / reference),
        ("  of which gaussians", stages["gaussians"], stages["gaussians"] / reference),
    ]
    print(f"{'what':34s} {'ms':>9s} {'x baseline':>11s}")
    for name, ms, ratio in rows:
        print(f"{name:34s} {ms:9.1f} {ratio:11.2f}")
    print(f"baseline again at the end: {reference_after:.1f} ms (load drift check)")
    print(f"CPU time (excludes waiting for a core): baseline {reference_cpu:.1f} ms, generate_scene median "
          f"{median_cpu:.1f} ms ({median_cpu / reference_cpu:.2f} x baseline)")
    print(f"objects {min(objects)}-{max(objects)} (median {statistics.median(objects)}), relationships "
          f"{min(relations)}-{max(relations)}, points {min(points)}-{max(points)}, splats {min(splats)}-{max(splats)}")
    v3 = _v3_against_v2(seeds)
    print(f"v3 preset on the same seeds: median {v3['v3_ms']:.1f} ms vs v2 {v3['v2_ms']:.1f} ms "
          f"({v3['ratio']:.2f} x), CPU {v3['v3_cpu_ms']:.1f} vs {v3['v2_cpu_ms']:.1f} ms ({v3['cpu_ratio']:.2f} x)")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "machine": platform.processor() or platform.machine(), "threads": os.environ.get("OMP_NUM_THREADS"),
        "scenes": args.scenes, "baseline_ms": reference, "baseline_ms_end": reference_after,
        "generate_scene_ms": {"median": median, "p90": float(np.percentile(per_scene, 90)), "all": per_scene},
        "ratio_to_baseline": median / reference, "stages_ms": stages,
        "cpu_ms": {"baseline": reference_cpu, "generate_scene_median": median_cpu, "all": per_scene_cpu},
        "objects": objects, "relationships": relations, "points": points, "splats": splats, "v3_vs_v2": v3,
    }, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
