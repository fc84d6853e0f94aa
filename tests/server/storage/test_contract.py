"""The Storage contract, against SQLite and PostgreSQL alike: graphs, jobs, the claimed queue, leases,
cancellation and idempotency keys, all surviving a reopen."""

from __future__ import annotations

import threading
import time

from graphwrit3r.schemas.api import ErrorInfo, JobStatus
from graphwrit3r.schemas.graph import Relationship, SceneGraph, SceneObject
from graphwrit3r.schemas.options import GenerateOptions
from graphwrit3r.server.storage import JobRecord, UploadedFile


def _graph(label: str) -> SceneGraph:
    objects = [SceneObject(id=0, label=label, center=(0, 0, 0), size=(1, 1, 1), yaw=0.5),
               SceneObject(id=3, label="floor", center=(0, 0, -1), size=(5, 5, 0.1), yaw=0.0)]
    return SceneGraph(objects=objects, relationships=[Relationship(subject=0, predicate="on", object=3)])


def test_graphs_round_trip_and_paginate_newest_first(open_store):
    storage = open_store()
    graphs = [_graph(f"thing{i}") for i in range(5)]
    for graph in graphs:
        storage.put_graph(graph, "inference")
    assert storage.get_graph(graphs[2].id) == graphs[2]
    page, cursor = storage.list_graphs(2, None)
    assert [s.id for s in page] == [graphs[4].id, graphs[3].id] and cursor is not None
    assert page[0].object_count == 2 and page[0].relationship_count == 1
    assert page[0].created_at == graphs[4].created_at
    page, cursor = storage.list_graphs(2, cursor)
    assert [s.id for s in page] == [graphs[2].id, graphs[1].id]
    page, cursor = storage.list_graphs(2, cursor)
    assert [s.id for s in page] == [graphs[0].id] and cursor is None
    assert storage.delete_graph(graphs[0].id) and not storage.delete_graph(graphs[0].id)
    assert storage.get_graph(graphs[0].id) is None and storage.count_graphs() == 4
    assert [g.id for g in storage.iter_graphs([graphs[1].id, "nope", graphs[3].id], 10)] == [graphs[3].id,
                                                                                               graphs[1].id]
    assert len(storage.iter_graphs(None, 3)) == 3


def test_jobs_round_trip_and_survive_reopen(open_store):
    storage = open_store()
    job = JobRecord(id="j1", options=GenerateOptions(max_objects=3),
                    files=[UploadedFile("gaussians", "/x/j1-gaussians.spz", "scan.spz", 123)])
    storage.put_job(job)
    job.status, job.attempts, job.progress = JobStatus.FAILED, 1, {"tokens": 7}
    job.error = ErrorInfo(code="ply_truncated", message="short", details={"n": 1})
    storage.put_job(JobRecord(id="j2"))
    storage.put_job(job)
    storage.close()
    reopened = open_store()
    loaded = reopened.get_job("j1")
    assert loaded == job
    assert isinstance(loaded.options, GenerateOptions) and loaded.options.model_fields_set == {"max_objects"}
    assert [j.id for j in reopened.jobs_with_status([JobStatus.QUEUED])] == ["j2"]
    assert reopened.count_jobs([JobStatus.QUEUED, JobStatus.FAILED]) == 2
    assert reopened.get_job("missing") is None


def test_concurrent_writers_do_not_lose_rows(open_store):
    storage = open_store()

    def write(offset: int) -> None:
        for i in range(25):
            storage.put_job(JobRecord(id=f"{offset}-{i}"))

    threads = [threading.Thread(target=write, args=(n,)) for n in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(storage.jobs_with_status([JobStatus.QUEUED])) == 100


def test_two_replicas_claiming_at_once_take_each_job_exactly_once(open_store):
    first, second = open_store(), open_store()  # two processes' connections to one store
    for i in range(40):
        first.insert_job(JobRecord(id=f"job-{i:02d}"))
    taken: dict[str, list[str]] = {"a": [], "b": []}

    def claim(store, owner: str) -> None:
        while batch := store.claim_jobs(owner, 3, 30.0):
            taken[owner] += [j.id for j in batch]
            assert all(j.status is JobStatus.RUNNING and j.attempts == 1 for j in batch)

    threads = [threading.Thread(target=claim, args=(first, "a")), threading.Thread(target=claim, args=(second, "b"))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    claimed = taken["a"] + taken["b"]
    assert sorted(claimed) == [f"job-{i:02d}" for i in range(40)]  # none twice, none left
    assert first.count_jobs([JobStatus.RUNNING]) == 40 and first.count_jobs([JobStatus.QUEUED]) == 0


def test_an_expired_lease_returns_the_job_then_fails_it_after_max_attempts(open_store):
    storage = open_store()
    storage.insert_job(JobRecord(id="j"))
    storage.insert_job(JobRecord(id="kept"))
    assert [j.id for j in storage.claim_jobs("dead-replica", 1, 0.3)] == ["j"]
    assert [j.id for j in storage.claim_jobs("live-replica", 1, 0.3)] == ["kept"]
    time.sleep(0.15)
    assert storage.renew_leases("live-replica", ["kept"], 30.0) == set()
    assert storage.requeue_stale(2, include_live=False) == []  # neither lease has run out yet
    time.sleep(0.4)
    back = storage.requeue_stale(2, include_live=False)
    assert [(j.id, j.status) for j in back] == [("j", JobStatus.QUEUED)]  # the renewed one stays running
    assert storage.get_job("kept").status is JobStatus.RUNNING
    again = storage.claim_jobs("another", 5, 0.1)
    assert [(j.id, j.attempts) for j in again] == [("j", 2)]
    time.sleep(0.3)
    failed = storage.requeue_stale(2, include_live=False)
    assert [(j.id, j.status, j.error.code) for j in failed] == [("j", JobStatus.FAILED, "interrupted")]
    assert storage.get_job("j").status is JobStatus.FAILED
    everything = storage.requeue_stale(2, include_live=True)  # a single process restarting takes all back
    assert [(j.id, j.status) for j in everything] == [("kept", JobStatus.QUEUED)]


def test_cancel_queued_only_while_queued_and_cancel_requests_reach_the_lease_holder(open_store):
    storage = open_store()
    for job_id in ("q", "r"):
        storage.insert_job(JobRecord(id=job_id))
    done = storage.cancel_queued("q")
    assert done is not None and done.status is JobStatus.CANCELLED and done.error.code == "cancelled"
    assert storage.get_job("q").status is JobStatus.CANCELLED and storage.cancel_queued("q") is None
    assert [j.id for j in storage.claim_jobs("w", 5, 30.0)] == ["r"]
    assert storage.cancel_queued("r") is None
    assert storage.renew_leases("w", ["r"], 30.0) == set()
    storage.request_cancel("r")
    assert storage.renew_leases("w", ["r"], 30.0) == {"r"}
    job = storage.get_job("r")
    job.status = JobStatus.CANCELLED
    storage.put_job(job)  # a final status clears the lease and the request
    assert storage.renew_leases("w", ["r"], 30.0) == set()


def test_idempotency_keys_are_atomic_and_survive_reopen(open_store):
    storage = open_store()
    assert storage.insert_job(JobRecord(id="first"), "key-1", "fp-a") is None
    hit = storage.insert_job(JobRecord(id="second"), "key-1", "fp-b")
    assert hit is not None and (hit.job_id, hit.fingerprint) == ("first", "fp-a")
    assert storage.get_job("second") is None  # the losing insert stored nothing
    results: list = []
    threads = [threading.Thread(target=lambda i=i: results.append(
        storage.insert_job(JobRecord(id=f"race-{i}"), "key-2", "fp"))) for i in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert sum(r is None for r in results) == 1 and storage.count_jobs([JobStatus.QUEUED]) == 2
    storage.close()
    reopened = open_store()
    found = reopened.find_idempotency_key("key-1")
    assert found is not None and found.job_id == "first" and reopened.find_idempotency_key("nope") is None
