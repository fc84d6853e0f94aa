"""The Storage contract, against SQLite and PostgreSQL alike: graphs, jobs, the claimed queue, leases and
their fencing, job events, cancellation and idempotency keys, all surviving a reopen."""

from __future__ import annotations

import threading
import time

from graphwrit3r.schemas.api import ErrorInfo, JobEventType, JobStatus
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
    lease_s = 2.0  # long enough that a loaded machine gets from the claims to the first check within it
    assert [j.id for j in storage.claim_jobs("dead-replica", 1, lease_s)] == ["j"]
    [kept] = storage.claim_jobs("live-replica", 1, lease_s)
    assert kept.id == "kept" and kept.fence == 1
    renewal = storage.renew_leases("live-replica", {"kept": kept.fence}, 30.0)
    assert renewal.cancel == set() and renewal.lost == set()
    assert storage.requeue_stale(2, include_live=False) == []  # neither lease has run out yet
    time.sleep(lease_s + 0.2)
    back = storage.requeue_stale(2, include_live=False)
    assert [(j.id, j.status) for j in back] == [("j", JobStatus.QUEUED)]  # the renewed one stays running
    assert storage.get_job("kept").status is JobStatus.RUNNING
    again = storage.claim_jobs("another", 5, 0.1)
    assert [(j.id, j.attempts, j.fence) for j in again] == [("j", 2, 2)]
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
    [claim] = storage.claim_jobs("w", 5, 30.0)
    assert claim.id == "r" and storage.cancel_queued("r") is None
    lease = {"r": claim.fence}
    assert storage.renew_leases("w", lease, 30.0).cancel == set()
    storage.request_cancel("r")
    assert storage.renew_leases("w", lease, 30.0).cancel == {"r"}
    claim.status = JobStatus.CANCELLED
    assert storage.save_claimed(claim)  # a final status clears the lease and the request
    renewal = storage.renew_leases("w", lease, 30.0)
    assert renewal.cancel == set() and renewal.lost == {"r"}
    assert [e.type for e in storage.read_events("q", -1, 10).events] == [JobEventType.STATUS, JobEventType.ERROR]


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


def _kinds(page) -> list[tuple[int, str]]:
    return [(e.seq, e.type.value) for e in page.events]


def test_events_are_numbered_per_job_stored_with_transitions_and_read_after_a_seq(open_store):
    storage = open_store()
    storage.insert_job(JobRecord(id="j"))
    storage.insert_job(JobRecord(id="other"))
    [job] = storage.claim_jobs("w", 1, 30.0)
    assert storage.append_events("j", [(JobEventType.PROGRESS, {"tokens": t}) for t in (5, 9)], fence=job.fence)
    page = storage.read_events("j", -1, 100)
    assert _kinds(page) == [(0, "status"), (1, "status"), (2, "stage"), (3, "progress"), (4, "progress")]
    assert page.events[1].data == {"status": "running", "attempt": 1} and not page.final
    assert _kinds(storage.read_events("j", 2, 1)) == [(3, "progress")]
    graph = _graph("chair")
    job.status, job.graph_id = JobStatus.SUCCEEDED, graph.id
    assert storage.save_claimed(job, graph, [(JobEventType.GRAPH, {"graph_id": graph.id})])
    storage.close()
    reopened = open_store()
    page = reopened.read_events("j", 3, 100)
    assert _kinds(page) == [(4, "progress"), (5, "graph")] and page.final
    assert page.events[-1].data == {"graph_id": graph.id} and reopened.get_graph(graph.id) == graph
    assert _kinds(reopened.read_events("other", -1, 100)) == [(0, "status")]  # each job counts from 0
    assert reopened.read_events("nope", -1, 10) is None


def test_concurrent_appenders_get_contiguous_seqs(open_store):
    first, second = open_store(), open_store()
    first.insert_job(JobRecord(id="j"))

    def append(store, offset: int) -> None:
        for i in range(30):
            assert store.append_events("j", [(JobEventType.PROGRESS, {"tokens": offset + i})])

    threads = [threading.Thread(target=append, args=(store, n * 100)) for n, store in enumerate((first, second))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    events = second.read_events("j", -1, 1000).events
    assert [e.seq for e in events] == list(range(61))
    for offset in (0, 100):  # each writer's events in its own order
        mine = [e.data["tokens"] for e in events[1:] if offset <= e.data["tokens"] < offset + 100]
        assert mine == list(range(offset, offset + 30))


def test_a_claim_whose_lease_ran_out_cannot_write_over_the_rerun(open_store):
    """The slow worker is alive but lost its lease: its record, graph and events are all refused."""
    slow_db, fast_db = open_store(), open_store()
    slow_db.insert_job(JobRecord(id="j"))
    [slow] = slow_db.claim_jobs("slow", 1, 0.2)
    time.sleep(0.35)
    assert [j.status for j in fast_db.requeue_stale(3, include_live=False)] == [JobStatus.QUEUED]
    slow.stage = "decode"
    assert not slow_db.save_claimed(slow)  # re-queued, not yet re-claimed
    [fast] = fast_db.claim_jobs("fast", 1, 30.0)
    assert fast.fence == slow.fence + 1 and fast.attempts == 2
    assert slow_db.renew_leases("slow", {"j": slow.fence}, 30.0).lost == {"j"}
    assert not slow_db.append_events("j", [(JobEventType.OBJECT, {"object": {}})], fence=slow.fence)
    late = _graph("slow-result")
    slow.status, slow.graph_id = JobStatus.SUCCEEDED, late.id
    wrote: list[str] = []
    assert not slow_db.save_claimed(slow, late, [(JobEventType.GRAPH, {"graph_id": late.id})],
                                    before_commit=lambda: wrote.append("slow"))
    assert fast_db.append_events("j", [(JobEventType.PROGRESS, {"tokens": 1})], fence=fast.fence)
    result = _graph("fast-result")
    fast.status, fast.graph_id = JobStatus.SUCCEEDED, result.id
    assert fast_db.save_claimed(fast, result, [(JobEventType.GRAPH, {"graph_id": result.id})],
                                before_commit=lambda: wrote.append("fast"))
    assert not slow_db.save_claimed(slow, late)  # nor after the re-run finished
    assert wrote == ["fast"]
    stored = slow_db.get_job("j")
    assert stored.status is JobStatus.SUCCEEDED and stored.graph_id == result.id and stored.attempts == 2
    assert slow_db.get_graph(late.id) is None and slow_db.count_graphs() == 1
    page = slow_db.read_events("j", -1, 100)
    assert [e.data.get("status") for e in page.events if e.type is JobEventType.STATUS] == [
        "queued", "running", "queued", "running"]
    assert [e.seq for e in page.events] == list(range(len(page.events)))
    assert [e.data for e in page.events if e.type is JobEventType.GRAPH] == [{"graph_id": result.id}]


def test_events_of_long_finished_jobs_are_pruned(open_store):
    storage = open_store()
    for job_id in ("done", "live"):
        storage.insert_job(JobRecord(id=job_id))
    assert storage.cancel_queued("done") is not None
    time.sleep(0.05)
    assert storage.prune_events(3600) == 0
    assert storage.prune_events(0.01) == 2  # the finished job's queued and error events
    assert storage.read_events("done", -1, 10).events == []
    assert len(storage.read_events("live", -1, 10).events) == 1
