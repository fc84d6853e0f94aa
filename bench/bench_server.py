"""Load test of a real ``graphwrit3r serve`` on 127.0.0.1: N concurrent clients uploading small scans.

Reports completed / failed / lost jobs, 5xx answers, p50/p95 latency, throughput, and the server's
RSS before and after; the baseline is one client measured in the same run. Bounded in clients,
requests and wall time; loopback only. Writes bench/results/bench_server.json.

    python bench/bench_server.py [--clients 8] [--requests 4] [--model DIR] [--time-limit 300]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import statistics
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import httpx
import numpy as np

from graphwrit3r.clients.local_server import LocalServer
from graphwrit3r.model.io import GaussianSplat, PointCloud, write_point_cloud_ply, write_spz

RESULTS = Path(__file__).resolve().parent / "results" / "bench_server.json"
OPTIONS = '{"max_objects": 4, "max_relationships": 4, "max_new_tokens": 128, "seed": 0}'
MAX_CLIENTS = 64


@dataclass
class RunStats:
    clients: int
    submitted: int = 0
    completed: int = 0
    failed: int = 0
    lost: int = 0
    server_errors: int = 0
    rejected_busy: int = 0
    latencies_s: list[float] = field(default_factory=list)
    wall_s: float = 0.0

    def summary(self) -> dict:
        lat = sorted(self.latencies_s)

        def pct(q: float) -> float:
            return lat[min(len(lat) - 1, int(q * len(lat)))] if lat else float("nan")

        out = {k: v for k, v in asdict(self).items() if k != "latencies_s"}
        out.update(p50_s=round(pct(0.50), 4), p95_s=round(pct(0.95), 4),
                   mean_s=round(statistics.fmean(lat), 4) if lat else float("nan"),
                   throughput_per_s=round(self.completed / self.wall_s, 3) if self.wall_s else 0.0)
        return out


def rss_bytes(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


def make_scans(directory: Path) -> list[tuple[str, Path]]:
    rng = np.random.default_rng(0)
    xyz = (rng.random((3000, 3)) * [5, 4, 2.6]).astype(np.float32)
    rgb = rng.random((3000, 3)).astype(np.float32)
    write_point_cloud_ply(directory / "room.ply", PointCloud(xyz=xyz, rgb=rgb))
    quat = rng.normal(size=(1500, 4)).astype(np.float32)
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    splats = GaussianSplat(xyz=xyz[:1500], rgb=rgb[:1500], opacity=np.full(1500, 0.8, np.float32),
                           scale=np.full((1500, 3), 0.02, np.float32), quat=quat)
    write_spz(directory / "room.spz", splats)
    return [("point_cloud", directory / "room.ply"), ("gaussians", directory / "room.spz")]


async def one_job(client: httpx.AsyncClient, scan: tuple[str, Path], stats: RunStats, deadline: float) -> None:
    field_name, path = scan
    started = time.perf_counter()
    files = {field_name: (path.name, path.read_bytes()), "options": (None, OPTIONS, "application/json")}
    while True:
        response = await client.post("/v1/scene-graphs", files=files)
        if response.status_code == 503 and "retry-after" in response.headers:
            stats.rejected_busy += 1
            await asyncio.sleep(min(1.0, float(response.headers["retry-after"])))
            continue
        break
    stats.submitted += 1
    if response.status_code >= 500:
        stats.server_errors += 1
    if response.status_code != 202:
        stats.failed += 1
        return
    job_id = response.json()["job_id"]
    while time.monotonic() < deadline:
        job = await client.get(f"/v1/jobs/{job_id}")
        if job.status_code >= 500:
            stats.server_errors += 1
        status = job.json().get("status") if job.status_code == 200 else None
        if status == "succeeded":
            stats.completed += 1
            stats.latencies_s.append(time.perf_counter() - started)
            return
        if status in ("failed", "cancelled"):
            stats.failed += 1
            return
        await asyncio.sleep(0.05)
    stats.lost += 1  # never reached a final state within the time limit


async def run_clients(url: str, clients: int, requests: int, scans, time_limit: float) -> RunStats:
    stats = RunStats(clients=clients)
    deadline = time.monotonic() + time_limit
    limits = httpx.Limits(max_connections=clients + 4)
    async with httpx.AsyncClient(base_url=url, timeout=60.0, limits=limits) as client:

        async def client_loop(index: int) -> None:
            for n in range(requests):
                if time.monotonic() > deadline:
                    return
                await one_job(client, scans[(index + n) % len(scans)], stats, deadline)

        started = time.perf_counter()
        await asyncio.gather(*(client_loop(i) for i in range(clients)))
        stats.wall_s = time.perf_counter() - started
    return stats


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--requests", type=int, default=4, help="Requests per client.")
    parser.add_argument("--model", type=Path, default=None, help="Checkpoint (default: tiny random one).")
    parser.add_argument("--concurrency", type=int, default=1, help="Server worker threads.")
    parser.add_argument("--time-limit", type=float, default=300.0, help="Seconds per phase, at most.")
    args = parser.parse_args()
    clients = max(1, min(args.clients, MAX_CLIENTS))
    with tempfile.TemporaryDirectory(prefix="bench-server-") as tmp:
        tmp_path = Path(tmp)
        model = args.model
        if model is None:
            from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

            model = make_random_checkpoint(tmp_path / "ckpt")
        scans = make_scans(tmp_path)
        server = LocalServer(model, data_dir=tmp_path / "data", env={
            "GRAPHWRIT3R_CONCURRENCY": str(args.concurrency), "GRAPHWRIT3R_MAX_QUEUE": "32",
            "GRAPHWRIT3R_LOG_LEVEL": "WARNING", "GRAPHWRIT3R_SHUTDOWN_GRACE_S": "5"}).start()
        try:
            pid = server.process.pid
            rss_start = rss_bytes(pid)
            baseline = asyncio.run(run_clients(server.url, 1, args.requests, scans, args.time_limit))
            rss_mid = rss_bytes(pid)
            loaded = asyncio.run(run_clients(server.url, clients, args.requests, scans, args.time_limit))
            time.sleep(2.0)  # let workers drain and free
            rss_end = rss_bytes(pid)
        finally:
            server.stop(signal.SIGTERM)
    base, load = baseline.summary(), loaded.summary()
    rows = [("clients", base["clients"], load["clients"]), ("submitted", base["submitted"], load["submitted"]),
            ("completed", base["completed"], load["completed"]), ("failed", base["failed"], load["failed"]),
            ("lost", base["lost"], load["lost"]), ("5xx", base["server_errors"], load["server_errors"]),
            ("503 retried", base["rejected_busy"], load["rejected_busy"]),
            ("p50 latency s", base["p50_s"], load["p50_s"]), ("p95 latency s", base["p95_s"], load["p95_s"]),
            ("throughput jobs/s", base["throughput_per_s"], load["throughput_per_s"])]
    print(f"{'metric':<20}{'baseline (1 client)':>22}{f'{clients} clients':>14}{'ratio':>9}")
    for name, b, n in rows:
        ratio = f"{n / b:.2f}" if isinstance(b, int | float) and b and b == b else "-"
        print(f"{name:<20}{b!s:>22}{n!s:>14}{ratio:>9}")
    drift = (rss_end - rss_start) / rss_start if rss_start else float("nan")
    print(f"server RSS MiB: start {rss_start / 2**20:.1f}, after baseline {rss_mid / 2**20:.1f}, "
          f"after load {rss_end / 2**20:.1f} ({drift:+.1%} vs start; target within 10%)")
    ok = load["lost"] == 0 and load["server_errors"] == 0 and abs(drift) <= 0.10
    result = {"baseline": base, "loaded": load, "rss_bytes": {"start": rss_start, "after_baseline": rss_mid,
              "end": rss_end}, "rss_drift": round(drift, 4), "targets_met": ok,
              "cpu_count": os.cpu_count(), "python": sys.version.split()[0]}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2))
    print(f"targets (0 lost, 0 5xx, RSS within 10%): {'met' if ok else 'NOT met'}; wrote {RESULTS}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
