"""Scale-out: one plain ``graphwrit3r serve`` vs Ray Serve with 1 and 2 model replicas, in one run.

Each setup gets the same load (``--requests`` uploads of a small room from ``--clients`` concurrent
clients, every job followed to its end) with the tiny random checkpoint by default, so it measures
the serving path (HTTP, queue, storage, batching, Ray hops), not the bundled model's decode. Also:
Ray with one replica and batching off (``max_batch 1``) for the ``@serve.batch`` gain, and a
projection of throughput on N GPUs from the measured per-replica rate. Run it inside a private
network namespace (Ray probes a public DNS address otherwise):

    ip netns exec gw-test python bench/bench_scale.py [--requests 24] [--clients 8] [--model DIR]

Writes bench/results/bench_scale.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

from graphwrit3r.clients.local_server import LocalServer, free_port
from graphwrit3r.model.io import PointCloud, write_point_cloud_ply

RESULTS = Path(__file__).resolve().parent / "results" / "bench_scale.json"
OPTIONS = '{"max_objects": 2, "max_relationships": 2, "max_new_tokens": 96, "seed": 0}'


def _one(client: httpx.Client, scan: bytes) -> tuple[float, int, str]:
    started = time.perf_counter()
    answer = client.post("/v1/scene-graphs", files={"point_cloud": ("room.ply", scan, "application/octet-stream"),
                                                   "options": (None, OPTIONS, "application/json")})
    if answer.status_code != 202:
        return time.perf_counter() - started, answer.status_code, "rejected"
    job_id = answer.json()["job_id"]
    while True:
        job = client.get(f"/v1/jobs/{job_id}").json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return time.perf_counter() - started, answer.status_code, job["status"]
        time.sleep(0.02)


def load(url: str, scan: bytes, requests: int, clients: int) -> dict:
    with httpx.Client(base_url=url, timeout=300) as client, ThreadPoolExecutor(clients) as pool:
        _one(client, scan)  # warm path (first graph, first batch) outside the timing
        started = time.perf_counter()
        results = list(pool.map(lambda _: _one(client, scan), range(requests)))
        wall = time.perf_counter() - started
    latencies = sorted(r[0] for r in results)
    return {
        "throughput_jobs_s": round(sum(r[2] == "succeeded" for r in results) / wall, 3),
        "p50_s": round(statistics.median(latencies), 3),
        "p95_s": round(latencies[min(len(latencies) - 1, int(0.95 * len(latencies)))], 3),
        "succeeded": sum(r[2] == "succeeded" for r in results),
        "http_5xx": sum(r[1] >= 500 for r in results),
        "wall_s": round(wall, 2),
    }


def wait_ready(url: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if httpx.get(url + "/readyz", timeout=5).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(1)
    raise RuntimeError(f"{url} not ready in {timeout} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--requests", type=int, default=24)
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--model", type=Path, default=None, help="Checkpoint (default: a tiny random one).")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench-scale-"))
    if args.model is None:
        from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

        args.model = make_random_checkpoint(work / "tiny")
    rng = np.random.default_rng(0)
    write_point_cloud_ply(work / "room.ply", PointCloud(xyz=rng.random((1500, 3), dtype=np.float32) * 3,
                                                       rgb=rng.random((1500, 3), dtype=np.float32)))
    scan = (work / "room.ply").read_bytes()
    results: dict[str, dict] = {}

    plain = LocalServer(args.model, data_dir=work / "plain", env={"GRAPHWRIT3R_MAX_QUEUE": "64", "GRAPHWRIT3R_MAX_BATCH": "4"}).start()
    try:
        results["plain server"] = load(plain.url, scan, args.requests, args.clients)
    finally:
        plain.stop()
    print("plain server", results["plain server"], flush=True)

    import ray
    from ray import serve

    from graphwrit3r.server.serve_ray import build_app

    os.environ.setdefault("RAY_SERVE_PROXY_READY_CHECK_TIMEOUT_S", "120")
    ray.init(num_cpus=2, object_store_memory=200 * 1024 * 1024, include_dashboard=False, log_to_driver=False)
    port = free_port()
    serve.start(http_options={"host": "127.0.0.1", "port": port})
    try:
        for name, replicas, batch in (("ray 1 replica", 1, 4), ("ray 2 replicas", 2, 4),
                                      ("ray 1 replica, no batching", 1, 1)):
            serve.run(build_app({"model_dir": str(args.model), "num_replicas": replicas, "num_cpus": 0.5,
                                 "max_batch": batch, "settings": {"data_dir": str(work / name.replace(" ", "-")),
                                                                  "max_queue": 64}}), blocking=False)
            wait_ready(f"http://127.0.0.1:{port}", 900)
            results[name] = load(f"http://127.0.0.1:{port}", scan, args.requests, args.clients)
            print(name, results[name], flush=True)
            serve.delete("default")
    finally:
        serve.shutdown()
        ray.shutdown()

    one, two = results["ray 1 replica"]["throughput_jobs_s"], results["ray 2 replicas"]["throughput_jobs_s"]
    unbatched = results["ray 1 replica, no batching"]["throughput_jobs_s"]
    efficiency = two / (2 * one) if one else 0.0
    summary = {
        "ray_2_vs_1_replicas": round(two / one, 2) if one else None,
        "ray_1_replica_vs_plain": round(one / results["plain server"]["throughput_jobs_s"], 2),
        "batching_gain": round(one / unbatched, 2) if unbatched else None,
        "scaling_efficiency_here": round(efficiency, 2),
        # one replica per GPU: replicas do not share compute there, so the ideal is N x one replica;
        # 'measured' carries this machine's efficiency (2 replicas on 2 shared cores: a lower bound)
        "projection_jobs_s": {n: {"ideal": round(n * one, 2), "at_measured_efficiency": round(n * one * (efficiency if n > 1 else 1.0), 2)}
                              for n in (1, 2, 4, 8)},
    }
    print(json.dumps(summary, indent=2))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"setups": results, "summary": summary,
                                   "load": {"requests": args.requests, "clients": args.clients,
                                            "model": "tiny random" if "tiny" in str(args.model) else str(args.model)}},
                                  indent=2))


if __name__ == "__main__":
    main()
