"""The Ray Serve deployment on a local Ray cluster: two model replicas behind the unchanged app.

Part of the default run where the machine allows it. Ray finds its node address by probing a public
DNS address, which hangs or fails on machines without outside network, so the cluster runs inside a
private network namespace with only loopback up: the test process's main thread enters a new one
(``unshare(CLONE_NEWNET)``, which needs root), every Ray process it starts inherits it, and the thread
returns to its own namespace afterwards. Without the ``ray`` extra, root or ``ip`` the tests skip
and say which is missing.
"""

from __future__ import annotations

import asyncio
import ctypes
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager, suppress
from pathlib import Path

import httpx
import pytest

pytestmark = [pytest.mark.ray, pytest.mark.timeout(900)]
ray = pytest.importorskip("ray", reason="the ray extra is not installed (pip install 'graphwrit3r[ray]')")

CLONE_NEWNET = 0x40000000  # <sched.h>; Python 3.11 has no os.unshare/os.setns
RETRY_AFTER_S = 5
PROXY_READY_ENV = "RAY_SERVE_PROXY_READY_CHECK_TIMEOUT_S"


def _netns_unavailable() -> str | None:
    """Why a private network namespace cannot be made here, or None when it may be."""
    if os.geteuid() != 0:
        return "the Ray tests need root to make a private network namespace (unshare CLONE_NEWNET)"
    if shutil.which("ip") is None:
        return "the Ray tests need `ip` (iproute2) to bring loopback up in a private network namespace"
    return None


@contextmanager
def private_network_namespace() -> Iterator[None]:
    """The calling thread in a new network namespace with only ``lo`` up, then back in its own.

    Namespaces belong to threads: processes and threads started from this one inherit the new
    namespace, the rest of the test session (its servers, its other threads) never sees it.
    """
    libc = ctypes.CDLL(None, use_errno=True)
    home = os.open("/proc/thread-self/ns/net", os.O_RDONLY)
    try:
        if libc.unshare(CLONE_NEWNET) != 0:
            pytest.skip(f"this machine refuses a private network namespace: {os.strerror(ctypes.get_errno())}")
        try:
            subprocess.run(["ip", "link", "set", "lo", "up"], check=True, capture_output=True)
            yield
        finally:
            if libc.setns(home, CLONE_NEWNET) != 0:
                raise OSError(ctypes.get_errno(), "could not return to the original network namespace")
    finally:
        os.close(home)


@contextmanager
def environment_restored(*names: str) -> Iterator[None]:
    """These variables as they were before, afterwards: what the cluster sets must not reach later tests
    (the servers they start read GRAPHWRIT3R_* settings from the environment)."""
    saved = {name: os.environ.get(name) for name in names}
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


@pytest.fixture(scope="module")
def cluster(checkpoint, tmp_path_factory):
    """Ray (2 CPUs, a 200 MB object store), Serve on a free port, the app with two model replicas."""
    reason = _netns_unavailable()
    if reason:
        pytest.skip(reason)
    from graphwrit3r.server.serve_overload import PROXY_CALLBACK_ENV, RETRY_AFTER_ENV

    set_by_cluster = (PROXY_CALLBACK_ENV, RETRY_AFTER_ENV, PROXY_READY_ENV)
    with private_network_namespace(), environment_restored(*set_by_cluster):
        yield from _cluster(checkpoint, tmp_path_factory)


def _cluster(checkpoint, tmp_path_factory):
    from ray import serve

    from graphwrit3r.clients.local_server import free_port
    from graphwrit3r.server.serve_overload import install_in_environment
    from graphwrit3r.server.serve_ray import build_app

    os.environ[PROXY_READY_ENV] = "120"  # slow starts on loaded machines
    data_dir = tmp_path_factory.mktemp("ray-data")
    port = free_port()
    install_in_environment(RETRY_AFTER_S)  # the proxy's own 503s answered with Retry-After, as `serve --ray` does
    _start_ray()
    serve.start(http_options={"host": "127.0.0.1", "port": port})
    app = build_app({"model_dir": str(checkpoint), "num_replicas": 2, "num_cpus": 0.5, "max_batch": 4,
                     "settings": {"data_dir": str(data_dir), "max_queue": 64, "max_attempts": 2,
                                  "lease_s": 5, "max_upload_bytes": 4 << 20}})
    serve.run(app, blocking=False)
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=120)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        try:
            if client.get("/readyz").status_code == 200:
                break
        except httpx.HTTPError:
            pass
        time.sleep(1)
    else:
        pytest.fail("the Serve app never answered /readyz 200")
    yield client, data_dir
    client.close()
    serve.shutdown()
    ray.shutdown()


def _children() -> set[int]:
    """Process ids whose parent is this process (from /proc: no psutil in the environment)."""
    pids = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        if ppid == os.getpid():
            pids.add(int(stat.parent.name))
    return pids


def _end(pids: set[int]) -> None:
    for pid in pids:
        with suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
        with suppress(ChildProcessError):
            os.waitpid(pid, 0)


def _start_ray(attempts: int = 3) -> None:
    """A local cluster, tried again when it misses Ray's start-up deadlines.

    The raylet gives its dashboard agent a fixed 15 s to report its ports and the driver gives the raylet
    30 s to register; a loaded machine can miss both on a cold start (the agent imports most of Ray), and
    the next try finds its modules cached. A failed try leaves its GCS and helpers running (``ray.shutdown``
    knows no node), so they are ended by id. A machine that misses the deadlines every time cannot run
    Ray: skip.
    """
    for _ in range(attempts):
        before = _children()
        try:
            ray.init(num_cpus=2, object_store_memory=200 * 1024 * 1024, include_dashboard=False,
                     log_to_driver=False)
            return
        except Exception as exc:  # Ray raises a bare Exception for a node that timed out during start-up
            ray.shutdown()
            _end(_children() - before)
            if "timed out during startup" not in str(exc):
                raise
            missed = exc
    pytest.skip(f"Ray's node missed its start-up deadline {attempts} times on this machine (too slow or "
                f"too loaded for the raylet's fixed wait for its agents): {missed}")


def _upload_all(api, client, path, n: int, workers: int) -> list[httpx.Response]:
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(lambda _: api.upload(client, {"point_cloud": path}), range(n)))


def _replica_jobs(client) -> dict[str, float]:
    counts = {}
    for line in client.get("/metrics").text.splitlines():
        if line.startswith("graphwrit3r_replica_jobs_total{"):
            label, value = line.rsplit(" ", 1)
            counts[label.split('"')[1]] = float(value)
    return counts


def test_thirty_concurrent_uploads_spread_over_both_replicas_none_lost(api, scans, cluster):
    client, _ = cluster
    answers = _upload_all(api, client, scans["ply_binary"][1], 30, 30)
    assert [r.status_code for r in answers] == [202] * 30, [r.text for r in answers if r.status_code != 202]
    jobs = [api.wait_for_job(client, r.json()["job_id"], timeout=600) for r in answers]
    assert [j["status"] for j in jobs] == ["succeeded"] * 30
    assert len({j["graph_id"] for j in jobs}) == 30
    served = _replica_jobs(client)
    assert len(served) == 2 and all(v > 0 for v in served.values()), served
    print(f"\n30 concurrent uploads: 30 accepted, 30 succeeded, 0 lost, 0 5xx; per replica {served}")


def test_kill_9_of_a_busy_replica_reruns_or_fails_its_jobs_never_loses_them(api, scans, cluster):
    from ray import serve

    client, _ = cluster
    graphs_before = client.get("/v1/scene-graphs", params={"limit": 1}).json()["total"]
    model = serve.get_deployment_handle("graphwrit3r-model", app_name="default")
    pids: set[int] = set()
    while len(pids) < 2:  # the router spreads calls, so both replicas answer soon
        pids.add(model.info.remote().result()["pid"])
    answers = _upload_all(api, client, scans["spz"][1], 16, 16)
    assert all(r.status_code == 202 for r in answers)
    ids = [r.json()["job_id"] for r in answers]
    deadline = time.monotonic() + 300
    while not any(client.get(f"/v1/jobs/{i}").json()["status"] == "running" for i in ids):
        assert time.monotonic() < deadline, "no job ever ran"
        time.sleep(0.1)
    victim = min(pids)
    os.kill(victim, signal.SIGKILL)
    jobs = [api.wait_for_job(client, i, timeout=600) for i in ids]
    statuses = [j["status"] for j in jobs]
    reruns = sum(j["attempts"] > 1 for j in jobs)
    failed = [j for j in jobs if j["status"] == "failed"]
    assert all(j["error"]["code"] == "replica_lost" for j in failed), failed
    assert statuses.count("succeeded") + len(failed) == 16  # every job ended, none lost
    graph_ids = [j["graph_id"] for j in jobs if j["status"] == "succeeded"]
    assert len(set(graph_ids)) == len(graph_ids)  # no job produced two graphs
    page = client.get("/v1/scene-graphs", params={"limit": 1}).json()
    assert page["total"] == graphs_before + len(graph_ids)  # the stored graphs are exactly the succeeded jobs
    print(f"\nkill -9 of replica pid {victim}: 16 submitted, {len(graph_ids)} completed, {reruns} re-run, "
          f"{len(failed)} failed replica_lost, 0 lost")


def test_a_full_deployment_queue_is_answered_by_the_proxy_as_json_503_with_retry_after(cluster):
    """Serve's proxy refuses what a deployment cannot queue; the middleware makes it the app's answer."""
    from ray import serve

    client, _ = cluster

    @serve.deployment(max_ongoing_requests=1, max_queued_requests=1, ray_actor_options={"num_cpus": 0})
    class SlowProbe:
        """One request at a time, one more waiting: every further concurrent request is refused."""

        async def __call__(self, request) -> str:
            await asyncio.sleep(float(request.query_params.get("s", "0")))
            return "done"

    serve.run(SlowProbe.bind(), name="overload-probe", route_prefix="/overload-probe")
    deadline = time.monotonic() + 60
    while client.get("/overload-probe").status_code != 200:  # the proxy learns new routes shortly after
        assert time.monotonic() < deadline, "the probe app never answered"
        time.sleep(0.5)
    with ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(lambda _: client.get("/overload-probe", params={"s": 5}), range(8)))
    statuses = sorted(r.status_code for r in answers)
    refused = [r for r in answers if r.status_code == 503]
    assert set(statuses) == {200, 503}, statuses  # one running and one queued get through, at least
    for r in refused:
        assert r.headers["content-type"].startswith("application/json"), r.text
        assert r.headers["retry-after"] == str(RETRY_AFTER_S)
        error = r.json()["error"]
        assert error["code"] == "queue_full" and error["message"], error
        assert "backpressure" in error["details"]["reason"].lower()
    serve.delete("overload-probe")
    print(f"\nfull queue (max_ongoing 1, max_queued 1), 8 concurrent: {statuses.count(200)} answered, "
          f"{len(refused)} refused 503 queue_full with Retry-After {RETRY_AFTER_S}")
