"""End-to-end benchmark: one ~100k-point room through ``GraphWriter.generate``, and cold start.

* warm room: a generated test room (``--points``, default 100,000) goes through
  ``GraphWriter.generate`` with the bundled model, best of ``--rounds`` rounds with the order
  turned each round, per stage from ``graph.timings_ms``. The in-run baseline is the same room
  with the decoder as it was before the static KV cache: ``GRAPHWRIT3R_STATIC_KV=0`` and the
  decode threads left at torch's setting (``GRAPHWRIT3R_DECODE_THREADS=0``). Its graph is
  compared with the default's, and so is one more (untimed) of the HF forward on the default's
  threads: another thread count changes float rounding, which may flip a near-tie argmax.
* cold start: a fresh interpreter reads the room from a PLY, imports ``graphwrit3r.model``,
  loads the model and answers the first request (best of ``--cold-rounds``), against a fresh
  ``python -c "import torch"`` in the same rounds: what a server start costs beyond torch itself.
* server start: a real ``graphwrit3r serve`` process (which loads and warms the model once before
  ``/readyz`` says ready), then the same room uploaded twice: seconds to ready, first-request
  latency and second-request latency (best of ``--server-rounds``), against the same bare
  ``import torch`` in the same rounds. A first request much slower than the second is warm-up
  the server failed to do.

Why these baselines: the machine is shared, so only ratios measured in the same run say anything.

    python bench/bench_e2e.py [--model DIR] [--points 100000] [--rounds 3] [--cold-rounds 2] [--server-rounds 1]
    python bench/bench_e2e.py --tiny   # tiny random model, small room: the code path in seconds

Prints a table and writes ``bench_e2e.json`` under ``--out`` (default ``bench/results``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import torch
from timing import best_of_turned

from graphwrit3r.clients.local_server import LocalServer
from graphwrit3r.clients.sync_client import GraphWriterClient
from graphwrit3r.model import GraphWriter
from graphwrit3r.model.checkpoint.store import default_model_dir
from graphwrit3r.model.io import write_point_cloud_ply
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas import GenerateOptions

RESULTS = Path(__file__).resolve().parent / "results"
TARGET_SECONDS = 1.5  # issue #28: a 100k-point room end to end on 2 cores with the bundled model
BASELINE_ENV = {"GRAPHWRIT3R_STATIC_KV": "0", "GRAPHWRIT3R_DECODE_THREADS": "0"}

# Run in a fresh interpreter; prints one JSON line. Time zero is the parent's spawn, so the
# interpreter's own start is in "total" (measured by the parent) but not in the stage times.
COLD_CHILD = """
import json, sys, time
t0 = time.perf_counter()
import torch
torch.set_num_threads(int(sys.argv[3]))
t_torch = time.perf_counter()
from graphwrit3r.clients.local_server import LocalServer
from graphwrit3r.clients.sync_client import GraphWriterClient
from graphwrit3r.model import GraphWriter
from graphwrit3r.model.io import read_point_cloud
from graphwrit3r.schemas import GenerateOptions
t_import = time.perf_counter()
writer = GraphWriter.from_pretrained(sys.argv[1] or None, device="cpu")
t_load = time.perf_counter()
graph = writer.generate(point_cloud=read_point_cloud(sys.argv[2]), options=GenerateOptions(max_new_tokens=int(sys.argv[4])))
t_first = time.perf_counter()
print(json.dumps({"import_torch": t_torch - t0, "import_graphwrit3r_model": t_import - t_torch,
                  "from_pretrained": t_load - t_import, "first_generate": t_first - t_load,
                  "objects": len(graph.objects)}))
"""


def room(points: int):
    """The first test-split room, sampled to exactly ``points`` points (as ``bench_grounding.py``)."""
    config = SynthConfig(points_per_m2=2000.0, min_points=points, max_points=points, make_gaussians=False)
    return generate_scene(scene_seed("test", 0), config).point_cloud


def model_dir(model: str | None, tiny: bool, scratch: Path) -> str:
    """The checkpoint directory: the one given, a tiny random one, or the bundled default."""
    if model:
        return model
    if tiny or not (default_model_dir() / "config.json").exists():
        from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

        return str(make_random_checkpoint(scratch / "tiny"))
    return str(default_model_dir())


def with_env(env: dict[str, str], fn: Callable[[], object]) -> Callable[[], object]:
    """``fn`` run with ``env`` set (the decoder reads its switches per call), the old values restored."""
    def go():
        previous = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            return fn()
        finally:
            for k, v in previous.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    return go


def warm_room(writer: GraphWriter, cloud, options: GenerateOptions, rounds: int) -> dict:
    """Seconds and stage ms of the fastest round of the default decoder and of the baseline."""
    walls: dict[str, list[tuple[float, dict, int]]] = {"default": [], "baseline": []}

    def timed(name: str) -> Callable[[], object]:
        def go():
            start = time.perf_counter()
            graph = writer.generate(point_cloud=cloud, options=options)
            walls[name].append((time.perf_counter() - start, dict(graph.timings_ms), len(graph.objects)))
            return graph
        return go

    best, graphs = best_of_turned({"default": timed("default"), "baseline": with_env(BASELINE_ENV, timed("baseline"))},
                                  rounds)
    out = {}
    for name, runs in walls.items():
        wall, stages, objects = min(runs, key=lambda r: r[0])
        out[name] = {"seconds": best[name], "stages_ms": stages, "objects": objects,
                     "relationships": len(graphs[name].relationships)}
    out["same_graph"] = same_graph(graphs["default"], graphs["baseline"])
    # Like with like: the HF forward on the default's decode threads (untimed), so a difference
    # is the decoder's, not float noise of another thread count flipping an argmax.
    hf = with_env({"GRAPHWRIT3R_STATIC_KV": "0"}, lambda: writer.generate(point_cloud=cloud, options=options))()
    out["same_graph_same_threads"] = same_graph(graphs["default"], hf)
    return out


def same_graph(a, b) -> bool:
    """Whether two graphs hold the same scene: a graph's own id, creation time and timings always differ,
    and confidences are compared to 1e-4 (two decoders' float rounding moves them by about 1e-6)."""
    volatile = {"id", "created_at", "timings_ms"}
    return _rounded(a.model_dump(exclude=volatile)) == _rounded(b.model_dump(exclude=volatile))


def _rounded(value):
    if isinstance(value, float):
        return round(value, 4)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    return value


def cold_start(directory: str, ply: Path, threads: int, max_new_tokens: int, rounds: int) -> dict:
    """Best wall seconds of a fresh process answering its first request, against ``import torch`` alone."""
    child = [sys.executable, "-c", COLD_CHILD, directory, str(ply), str(threads), str(max_new_tokens)]
    parts: list[dict] = []

    def first_request():
        done = subprocess.run(child, check=True, capture_output=True, text=True, timeout=600)
        parts.append(json.loads(done.stdout.strip().splitlines()[-1]))

    def torch_only():
        subprocess.run([sys.executable, "-c", "import torch"], check=True, timeout=600)

    best, _ = best_of_turned({"python -c 'import torch'": torch_only, "first request": first_request}, rounds)
    fastest = {k: min(p[k] for p in parts) for k in parts[0] if k != "objects"}
    return {"seconds": best, "stages_s": fastest}


def server_start(directory: str, ply: Path, threads: int, options: GenerateOptions, rounds: int) -> dict:
    """A real server process: seconds to ready, then the first and second request, against ``import torch``."""
    parts: list[dict[str, float]] = []

    def serve_twice():
        started = time.perf_counter()
        with LocalServer(directory, threads=threads, ready_timeout_s=1800.0) as server:
            ready = time.perf_counter()
            latencies = []
            with GraphWriterClient(server.url) as client:
                for _ in range(2):
                    t = time.perf_counter()
                    client.generate_blocking(point_cloud=ply, options=options)
                    latencies.append(time.perf_counter() - t)
        parts.append({"ready": ready - started, "first_request": latencies[0], "second_request": latencies[1]})

    def torch_only():
        subprocess.run([sys.executable, "-c", "import torch"], check=True, timeout=600)

    best, _ = best_of_turned({"python -c 'import torch'": torch_only, "server": serve_twice}, rounds)
    return {"import_torch": best["python -c 'import torch'"],
            **{k: min(p[k] for p in parts) for k in parts[0]}}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model")
    parser.add_argument("--tiny", action="store_true", help="a tiny random checkpoint (the code path, not a figure)")
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--cold-rounds", type=int, default=2, help="0 skips the cold start")
    parser.add_argument("--server-rounds", type=int, default=1, help="0 skips the server start")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--max-new-tokens", type=int, default=2048)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    options = GenerateOptions(max_new_tokens=args.max_new_tokens)
    cloud = room(args.points)
    with tempfile.TemporaryDirectory() as tmp:
        directory = model_dir(args.model, args.tiny, Path(tmp))
        writer = GraphWriter.from_pretrained(directory, device="cpu")
        writer.warmup()
        warm = warm_room(writer, cloud, options, args.rounds)
        cold = served = None
        ply = Path(tmp) / "room.ply"
        write_point_cloud_ply(ply, cloud)
        if args.cold_rounds:
            cold = cold_start(directory, ply, args.threads, args.max_new_tokens, args.cold_rounds)
        if args.server_rounds:
            served = server_start(directory, ply, args.threads, options, args.server_rounds)
    report = {"points": len(cloud), "model": writer.info.name, "rounds": args.rounds, "threads": args.threads,
              "warm": warm, "cold": cold, "server": served,
              "target_seconds": TARGET_SECONDS,
              "machine": {"python": platform.python_version(), "torch": torch.__version__,
                          "cpus": os.cpu_count(), "load_average": os.getloadavg()}}
    print_report(report)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_e2e.json").write_text(json.dumps(report, indent=1))
    return report


def print_report(report: dict) -> None:
    warm = report["warm"]
    base = warm["baseline"]["seconds"]
    print(f"room: {report['points']:,} points, model {report['model']}, {report['threads']} threads, "
          f"best of {report['rounds']} turned rounds, load average {report['machine']['load_average'][0]:.1f}")
    print(f"{'end to end':<52}{'seconds':>10}{'vs baseline':>13}")
    for name, label in (("baseline", "baseline (GRAPHWRIT3R_STATIC_KV=0, torch threads)"), ("default", "default")):
        print(f"{label:<52}{warm[name]['seconds']:>10.3f}{base / warm[name]['seconds']:>12.2f}x")
    stages = sorted(set(warm["default"]["stages_ms"]) | set(warm["baseline"]["stages_ms"]))
    print(f"{'stage ms (fastest round)':<30}{'default':>11}{'baseline':>11}")
    for stage in stages:
        print(f"{stage:<30}{warm['default']['stages_ms'].get(stage, float('nan')):>11.0f}"
              f"{warm['baseline']['stages_ms'].get(stage, float('nan')):>11.0f}")
    print(f"objects {warm['default']['objects']}, relationships {warm['default']['relationships']}; "
          f"target <= {report['target_seconds']} s")
    print(f"same graph as the baseline: {warm['same_graph']} (other decode threads); "
          f"as the HF forward on the same threads: {warm['same_graph_same_threads']}")
    cold = report["cold"]
    if cold:
        torch_s = cold["seconds"]["python -c 'import torch'"]
        first = cold["seconds"]["first request"]
        print(f"cold start: fresh process to first graph {first:.2f} s vs python -c 'import torch' {torch_s:.2f} s "
              f"({first / torch_s:.1f}x)")
        print("  fastest parts, s: " + ", ".join(f"{k} {v:.2f}" for k, v in cold["stages_s"].items()))
    served = report["server"]
    if served:
        print(f"server: ready {served['ready']:.2f} s after spawn (python -c 'import torch' {served['import_torch']:.2f} s, "
              f"{served['ready'] / served['import_torch']:.1f}x); first request {served['first_request']:.2f} s, "
              f"second {served['second_request']:.2f} s ({served['first_request'] / served['second_request']:.2f}x)")


if __name__ == "__main__":
    main()
