"""The job engine without HTTP: failures become typed job errors, recovery handles lost uploads."""

from __future__ import annotations

import asyncio
import shutil
import threading
import time
from contextlib import contextmanager

import pytest

from graphwrit3r.model import DecodeEvent
from graphwrit3r.model.io import read_scan
from graphwrit3r.schemas.api import JobEventType, JobStatus
from graphwrit3r.schemas.graph import ModelInfo, SceneGraph, SceneObject
from graphwrit3r.schemas.options import GenerateOptions
from graphwrit3r.server.errors import ApiError
from graphwrit3r.server.events import EventLog
from graphwrit3r.server.jobs import JobService
from graphwrit3r.server.metrics import ServerMetrics
from graphwrit3r.server.settings import ServerSettings
from graphwrit3r.server.storage import JobRecord, SQLiteStorage, UploadedFile
from graphwrit3r.server.storage.base import LeaseRenewal


class BrokenModel:
    """A model whose decoder crashes, or ends without a graph."""

    def __init__(self, api, mode: str) -> None:
        self.info = api.ControlledModel.info
        self.mode = mode

    def warmup(self) -> None:
        pass

    def stream(self, **kwargs):
        yield from ()
        if self.mode == "crash":
            raise RuntimeError("decoder exploded")


@contextmanager
def job_service(tmp_path, make_events=None, storage=None, **settings):
    """A JobService on its own SQLite file (or ``storage``) and event loop; ``make_events(loop, storage)``
    swaps the event log."""
    loop = asyncio.new_event_loop()
    storage = storage or SQLiteStorage(tmp_path / "db.sqlite3")
    events = make_events(loop, storage) if make_events else EventLog(loop, storage)
    jobs = JobService(ServerSettings(data_dir=tmp_path, **settings), storage, events, ServerMetrics(), read_scan)
    try:
        yield jobs
    finally:
        jobs.shutdown(1.0)
        storage.close()
        loop.close()


@pytest.fixture
def service(tmp_path):
    with job_service(tmp_path, max_queue=2) as jobs:
        yield jobs


def _upload(tmp_path, scans, job_id: str, name: str = "ply_binary") -> list[UploadedFile]:
    field, source = scans[name]
    target = tmp_path / f"{job_id}-{field}{source.suffix}"
    shutil.copy(source, target)
    return [UploadedFile(field, str(target), source.name, target.stat().st_size)]


def _wait(service: JobService, job_id: str) -> JobRecord:
    deadline = time.monotonic() + 60  # generous: CI machines may be loaded
    while time.monotonic() < deadline:
        job = service.get(job_id)
        if job is not None and job.status.is_final:
            return job
        time.sleep(0.01)
    raise AssertionError("job did not finish")


@pytest.mark.parametrize(("mode", "message"), [("crash", "decoder exploded"), ("empty", "without a graph")])
def test_model_failures_become_inference_failed(service, api, scans, tmp_path, mode, message):
    service.submit("j", _upload(tmp_path, scans, "j"), GenerateOptions(), None)
    service.start(BrokenModel(api, mode))
    job = _wait(service, "j")
    assert job.status is JobStatus.FAILED and job.error.code == "inference_failed"
    assert message in job.error.message
    assert not any(tmp_path.glob("j-*")), "upload kept after the job ended"


def test_a_scan_broken_after_upload_fails_with_the_reader_code(service, api, scans, tmp_path):
    files = _upload(tmp_path, scans, "j")
    with open(files[0].path, "r+b") as f:
        f.truncate(200)
    service.submit("j", files, GenerateOptions(), None)
    service.start(api.ControlledModel())
    job = _wait(service, "j")
    assert job.status is JobStatus.FAILED and job.error.code == "ply_truncated"


def test_queue_limit_and_queued_cancel(service, api, scans, tmp_path):
    for job_id in ("a", "b"):
        service.submit(job_id, _upload(tmp_path, scans, job_id), GenerateOptions(), None)
    with pytest.raises(ApiError) as raised:
        service.submit("c", [], GenerateOptions(), None)
    assert raised.value.status == 503 and raised.value.headers["Retry-After"] == "5"
    assert service.cancel("a").status is JobStatus.CANCELLED and service.queue_depth == 1
    with pytest.raises(ApiError):
        service.cancel("nope")
    service.start(api.ControlledModel())
    assert _wait(service, "b").status is JobStatus.SUCCEEDED
    assert service.get("a").status is JobStatus.CANCELLED


def test_recovery_fails_jobs_whose_upload_is_gone(service, api, scans, tmp_path):
    files = _upload(tmp_path, scans, "lost")
    service.storage.put_job(JobRecord(id="lost", files=files, status=JobStatus.RUNNING, attempts=1))
    service.storage.put_job(JobRecord(id="kept", files=_upload(tmp_path, scans, "kept")))
    (tmp_path / files[0].path).unlink()
    service.recover()
    lost = service.get("lost")
    assert lost.status is JobStatus.FAILED and lost.error.code == "upload_missing"
    assert service.queue_depth == 1
    service.start(api.ControlledModel())
    assert _wait(service, "kept").status is JobStatus.SUCCEEDED


def test_real_model_batches_queued_jobs(service, scans, tmp_path, checkpoint):
    """Jobs queued before the workers start are decoded together through GraphWriter.generate_batch."""
    from graphwrit3r.model import GraphWriter

    model = GraphWriter.from_pretrained(checkpoint)
    calls: list[int] = []
    original = model.generate_batch

    def counting_batch(requests, should_stop=None):
        calls.append(len(requests))
        return original(requests, should_stop=should_stop)

    model.generate_batch = counting_batch
    service.settings.max_queue = 8
    options = GenerateOptions(max_objects=2, max_relationships=2, max_new_tokens=96, seed=0)
    for job_id, name in (("a", "ply_binary"), ("b", "spz"), ("c", "ply_3dgs")):
        service.submit(job_id, _upload(tmp_path, scans, job_id, name), options, None)
    service.start(model)
    jobs = [_wait(service, job_id) for job_id in "abc"]
    assert [j.status for j in jobs] == [JobStatus.SUCCEEDED] * 3, [j.error for j in jobs]
    assert calls == [3]
    graphs = [service.storage.get_graph(j.graph_id) for j in jobs]
    assert [g.inputs[0].format for g in graphs] == ["ply_point_cloud", "spz", "ply_3dgs"]


def test_the_job_is_stored_as_finished_before_its_last_event(api, scans, tmp_path):
    """A client that has the graph (or the error) and then asks for the job must not see it running."""
    with job_service(tmp_path) as jobs:
        seen: list[tuple[str, str, str]] = []  # (last event, job, its stored status when that event showed)
        stop = threading.Event()

        def watch() -> None:  # another connection, reading as a follower on another replica would
            reader = SQLiteStorage(tmp_path / "db.sqlite3")
            while not stop.is_set():
                for job_id in ("ok", "bad"):
                    page = reader.read_events(job_id, -1, 1000)
                    last = page.events[-1] if page and page.events else None
                    done = {(kind, job) for kind, job, _ in seen}
                    if last is not None and last.type.value in ("graph", "error") and (last.type.value, job_id) not in done:
                        seen.append((last.type.value, job_id, reader.get_job(job_id).status.value))
                time.sleep(0.002)
            reader.close()

        watcher = threading.Thread(target=watch)
        watcher.start()
        jobs.submit("ok", _upload(tmp_path, scans, "ok"), GenerateOptions(), None)
        jobs.start(api.ControlledModel())
        assert _wait(jobs, "ok").status is JobStatus.SUCCEEDED
        broken = _upload(tmp_path, scans, "bad")
        with open(broken[0].path, "r+b") as f:
            f.truncate(200)
        jobs.submit("bad", broken, GenerateOptions(), None)
        assert _wait(jobs, "bad").status is JobStatus.FAILED
        time.sleep(0.05)
        stop.set()
        watcher.join()
        assert seen == [("graph", "ok", "succeeded"), ("error", "bad", "failed")]


class StallingModel:
    """One long decode step that does not look at ``should_stop`` (a slow GPU kernel): the worker is alive
    but cannot notice anything until the step ends, then yields its own graph (one ``stale`` object)."""

    info = ModelInfo(name="stalling-fake", version="1")

    def __init__(self) -> None:
        self.started, self.release = threading.Event(), threading.Event()

    def warmup(self) -> None:
        pass

    def stream(self, point_cloud=None, gaussians=None, options=None, inputs=None, should_stop=None):
        yield DecodeEvent("stage", {"stage": "decode"})
        self.started.set()
        self.release.wait(60)
        graph = SceneGraph(model=self.info, inputs=inputs or [],
                           objects=[SceneObject(id=0, label="stale", center=(0, 0, 0), size=(1, 1, 1), yaw=0.0)])
        yield DecodeEvent("graph", {"graph": graph.model_dump(mode="json")})


class StalledHeartbeat(SQLiteStorage):
    """A process whose heartbeats stop reaching the database (paused, or cut off from it): its leases run out
    while its worker still runs."""

    def renew_leases(self, owner, leases, lease_s):
        return LeaseRenewal()


def test_a_worker_whose_lease_ran_out_cannot_overwrite_the_rerun(api, scans, tmp_path):
    """Two replicas on one database: the slow one's lease expires mid-decode, the other re-runs the job;
    when the slow one finally ends, its graph, status and events are all refused."""
    slow_model = StallingModel()
    stalled = StalledHeartbeat(tmp_path / "db.sqlite3")
    with job_service(tmp_path, storage=stalled, lease_s=0.5) as slow, job_service(tmp_path, lease_s=0.5) as fast:
        slow.submit("j", _upload(tmp_path, scans, "j"), GenerateOptions(), None)
        slow.start(slow_model)
        assert slow_model.started.wait(60)
        fast.start(api.ControlledModel())  # its heartbeat takes the expired job back, its worker re-runs it
        rerun = _wait(fast, "j")
        assert rerun.status is JobStatus.SUCCEEDED and rerun.attempts == 2
        slow_model.release.set()
        lost = slow.metrics.jobs.labels("lease_lost")
        deadline = time.monotonic() + 60
        while lost._value.get() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert lost._value.get() == 1 and slow.metrics.jobs.labels("succeeded")._value.get() == 0
        stored = fast.get("j")
        assert (stored.status, stored.graph_id, stored.attempts) == (JobStatus.SUCCEEDED, rerun.graph_id, 2)
        assert [o.label for o in fast.storage.get_graph(rerun.graph_id).objects] == ["floor", "chair"]
        assert fast.storage.count_graphs() == 1  # the stale graph was never stored
        events = fast.storage.read_events("j", -1, 1000).events
        assert [e.seq for e in events] == list(range(len(events)))
        assert [e.data for e in events if e.type is JobEventType.GRAPH] == [{"graph_id": rerun.graph_id}]
        assert [e.data["status"] for e in events if e.type is JobEventType.STATUS] == [
            "queued", "running", "queued", "running"]
