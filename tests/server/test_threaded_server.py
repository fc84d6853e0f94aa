"""Settings-dependent behaviour on a real uvicorn (in a thread) with a model the test controls."""

from __future__ import annotations

import time

import orjson

from graphwrit3r.schemas.api import JobStatus
from graphwrit3r.server.storage import SQLiteStorage


def _submit(api, client, scans, wait=False):
    return api.upload(client, {"point_cloud": scans["ply_binary"][1]}, wait=wait)


def test_queue_full_is_503_with_retry_after_and_cancellation(api, scans, tmp_path):
    model = api.ControlledModel(blocking=True)
    with api.threaded_app(tmp_path, model, max_queue=1, concurrency=1, retry_after_s=7) as srv, srv.client() as c:
        running = _submit(api, c, scans).json()["job_id"]
        assert model.started.wait(10)
        queued = _submit(api, c, scans).json()["job_id"]
        full = _submit(api, c, scans)
        error = api.assert_error(full, 503, "queue_full")
        assert full.headers["retry-after"] == "7" and error["details"]["max_queue"] == 1
        assert c.get(f"/v1/jobs/{queued}").json()["status"] == "queued"
        assert c.get("/readyz").json()["queue_depth"] == 1
        # cancelling a queued job is immediate; a running one stops at its next decode step
        assert c.delete(f"/v1/jobs/{queued}").json()["status"] == "cancelled"
        assert c.delete(f"/v1/jobs/{running}").status_code == 200
        job = api.wait_for_job(c, running, timeout=60)
        assert job["status"] == "cancelled" and job["error"]["code"] == "cancelled"
        events = c.get(f"/v1/jobs/{running}/events").text
        assert events.rstrip().splitlines()[-2] == "event: error"
        assert c.delete(f"/v1/jobs/{running}").json()["status"] == "cancelled"  # idempotent
        api.assert_error(c.delete("/v1/jobs/missing"), 404, "job_not_found")
        assert not list((tmp_path / "uploads").iterdir()), "cancelled uploads not deleted"


def test_inference_timeout_fails_the_job_and_wait_gives_504(api, scans, tmp_path):
    model = api.ControlledModel(blocking=True)
    with api.threaded_app(tmp_path, model, inference_timeout_s=0.3) as srv, srv.client() as c:
        response = _submit(api, c, scans, wait=True)
        error = api.assert_error(response, 504, "inference_timeout")
        job = c.get(f"/v1/jobs/{error['details']['job_id']}").json()
        assert job["status"] == "failed" and job["error"]["code"] == "inference_timeout"


def test_api_keys_and_cors(api, scans, tmp_path):
    model = api.ControlledModel()
    app = api.threaded_app(tmp_path, model, api_keys=["s3cret"], cors_origins=["https://ar.example"])
    with app as srv, srv.client() as c:
        api.assert_error(c.get("/v1/scene-graphs"), 401, "unauthorized")
        api.assert_error(c.get("/v1/scene-graphs", headers={"X-API-Key": "wrong"}), 401, "unauthorized")
        assert c.get("/v1/scene-graphs", headers={"X-API-Key": "s3cret"}).status_code == 200
        assert c.get("/v1/scene-graphs", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        assert c.get("/healthz").status_code == 200 and c.get("/readyz").status_code == 200
        preflight = c.options("/v1/scene-graphs", headers={
            "Origin": "https://ar.example", "Access-Control-Request-Method": "POST"})
        assert preflight.headers["access-control-allow-origin"] == "https://ar.example"
        other = c.get("/healthz", headers={"Origin": "https://evil.example"})
        assert "access-control-allow-origin" not in other.headers


def test_graceful_shutdown_requeues_in_flight_work(api, scans, tmp_path):
    model = api.ControlledModel(blocking=True)
    with api.threaded_app(tmp_path, model, shutdown_grace_s=0.2) as srv, srv.client() as c:
        running = _submit(api, c, scans).json()["job_id"]
        assert model.started.wait(10)
        queued = _submit(api, c, scans).json()["job_id"]
    storage = SQLiteStorage(tmp_path / "graphwrit3r.sqlite3")
    assert storage.get_job(running).status is JobStatus.QUEUED  # interrupted by shutdown: back in line
    assert storage.get_job(queued).status is JobStatus.QUEUED
    storage.close()
    with api.threaded_app(tmp_path, api.ControlledModel()) as srv, srv.client() as c:
        for job_id in (running, queued):
            job = api.wait_for_job(c, job_id, timeout=60)
            assert job["status"] == "succeeded", job
            graph = c.get(f"/v1/scene-graphs/{job['graph_id']}").json()
            assert [o["label"] for o in graph["objects"]] == ["floor", "chair"]


def test_queued_jobs_are_batched_through_generate_batch(api, scans, tmp_path):
    model = api.ControlledModel(blocking=True, batching=True)
    with api.threaded_app(tmp_path, model, max_batch=3, concurrency=1) as srv, srv.client() as c:
        first = _submit(api, c, scans).json()["job_id"]  # taken alone: the worker was idle
        assert model.started.wait(10)
        rest = [_submit(api, c, scans).json()["job_id"] for _ in range(3)]
        model.release.set()
        jobs = [api.wait_for_job(c, job_id, timeout=60) for job_id in (first, *rest)]
        assert [j["status"] for j in jobs] == ["succeeded"] * 4
        assert model.batches == [3]
        # a batched job still streams its objects and relationships before the graph
        kinds = [line[len("event: "):] for line in c.get(f"/v1/jobs/{rest[0]}/events").text.splitlines()
                 if line.startswith("event: ")]
        assert kinds[-4:] == ["object", "object", "relationship", "graph"]
        metrics = c.get("/metrics").text
        # the first job alone and the three together: every batch is observed, size 1 included
        assert "graphwrit3r_batch_size_count 2.0" in metrics and "graphwrit3r_batch_size_sum 4.0" in metrics


def test_cancel_and_timeout_stop_a_running_batch_within_two_seconds(api, scans, tmp_path):
    """The batch decode gets should_stop: one job's cancel ends the batch, the others finish one by one."""
    import threading

    from graphwrit3r.clients.local_server import ThreadedServer
    from graphwrit3r.server.app import create_app
    from graphwrit3r.server.settings import ServerSettings

    model = api.ControlledModel(blocking=True, batching=True)
    ready = threading.Event()
    model.warmup = lambda: ready.wait(30)
    app = create_app(ServerSettings(data_dir=tmp_path, max_batch=3, concurrency=1), model=model)
    with ThreadedServer(app, ready_path="/healthz") as srv, srv.client() as c:
        ids = [_submit(api, c, scans).json()["job_id"] for _ in range(3)]
        ready.set()
        assert model.started.wait(10)
        assert model.batches == [3]
        started = time.monotonic()
        c.delete(f"/v1/jobs/{ids[1]}")
        while c.get(f"/v1/jobs/{ids[1]}").json()["status"] != "cancelled":
            assert time.monotonic() - started < 2.0, "cancel inside a batch took over 2 s"
            time.sleep(0.02)
        model.release.set()
        jobs = [api.wait_for_job(c, job_id, timeout=60) for job_id in ids]
        assert [j["status"] for j in jobs] == ["succeeded", "cancelled", "succeeded"]


def test_upload_is_accepted_before_the_model_is_ready(api, scans, tmp_path):
    """Jobs queue durably while the model loads; /readyz says 503 until it is warmed up."""
    from graphwrit3r.clients.local_server import ThreadedServer
    from graphwrit3r.server.app import create_app
    from graphwrit3r.server.settings import ServerSettings

    slow = api.ControlledModel()
    slow.warmup = lambda: time.sleep(1.0)
    app = create_app(ServerSettings(data_dir=tmp_path), model=slow)
    with ThreadedServer(app, ready_path="/healthz") as srv, srv.client() as c:
        ready = c.get("/readyz")
        assert ready.status_code == 503 and ready.json()["ready"] is False
        job_id = _submit(api, c, scans).json()["job_id"]
        assert api.wait_for_job(c, job_id, timeout=60)["status"] == "succeeded"
        assert c.get("/readyz").status_code == 200
        assert orjson.loads(c.get(f"/v1/jobs/{job_id}").content)["attempts"] == 1


def test_model_load_failure_is_reported_on_readyz(tmp_path):
    from graphwrit3r.clients.local_server import ThreadedServer
    from graphwrit3r.server.app import create_app
    from graphwrit3r.server.settings import ServerSettings

    def broken_loader(settings):
        raise ValueError("config.json is not a GraphWrit3R config")

    app = create_app(ServerSettings(data_dir=tmp_path), model_loader=broken_loader)
    with ThreadedServer(app, ready_path="/healthz") as srv, srv.client() as c:
        deadline = time.monotonic() + 60
        while "config.json" not in (c.get("/readyz").json()["detail"] or "") and time.monotonic() < deadline:
            time.sleep(0.02)
        ready = c.get("/readyz")
        assert ready.status_code == 503 and not ready.json()["ready"]
        assert ready.json()["detail"] == "ValueError: config.json is not a GraphWrit3R config"
