"""The Ray Serve deployment on a local Ray cluster: two model replicas behind the unchanged app.

Opt-in (``-m ray``): Ray needs a private network namespace on machines without outside DNS, and a
cluster takes minutes to come up on a loaded 2-core machine. Run it as
``ip netns add gw-test; ip netns exec gw-test ip link set lo up;
ip netns exec gw-test .venv/bin/python -m pytest tests/server/test_serve_ray.py -m ray``.
"""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

pytestmark = [pytest.mark.ray, pytest.mark.timeout(1200)]
ray = pytest.importorskip("ray", reason="the ray extra is not installed (pip install 'graphwrit3r[ray]')")


@pytest.fixture(scope="module")
def cluster(checkpoint, tmp_path_factory):
    """Ray (2 CPUs, a 200 MB object store), Serve on a free port, the app with two model replicas."""
    from ray import serve

    from graphwrit3r.clients.local_server import free_port
    from graphwrit3r.server.serve_overload import install_in_environment
    from graphwrit3r.server.serve_ray import build_app

    os.environ.setdefault("RAY_SERVE_PROXY_READY_CHECK_TIMEOUT_S", "120")  # slow starts on loaded machines
    data_dir = tmp_path_factory.mktemp("ray-data")
    port = free_port()
    install_in_environment(5)  # the proxy's own 503s answered with Retry-After, as `serve --ray` does
    ray.init(num_cpus=2, object_store_memory=200 * 1024 * 1024, include_dashboard=False, log_to_driver=False)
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
