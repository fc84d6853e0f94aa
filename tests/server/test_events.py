"""Following job events from storage: in order, resumable after a seq, ending when the job is final, and
seen through a second connection to the same database (another process) without a local wake-up."""

from __future__ import annotations

import asyncio
import threading

from graphwrit3r.schemas.api import JobEventType, JobStatus
from graphwrit3r.schemas.graph import SceneGraph, SceneObject
from graphwrit3r.server.events import EventLog
from graphwrit3r.server.storage import JobRecord, SQLiteStorage


def _run_job(storage: SQLiteStorage, notify=None, tokens: int = 20) -> SceneGraph:
    """What a worker writes: the claim, progress events, then the graph with the final status."""
    [job] = storage.claim_jobs("w", 1, 30.0)
    for i in range(tokens):
        assert storage.append_events(job.id, [(JobEventType.PROGRESS, {"tokens": i})], fence=job.fence)
        if notify:
            notify(job.id)
    graph = SceneGraph(objects=[SceneObject(id=0, label="bed", center=(1, 1, 0.3), size=(2, 1.6, 0.5), yaw=0)])
    job.status, job.graph_id = JobStatus.SUCCEEDED, graph.id
    assert storage.save_claimed(job, graph, [(JobEventType.GRAPH, {"graph_id": graph.id})])
    if notify:
        notify(job.id)
    return graph


def test_follow_sees_events_from_another_thread_in_order_and_resumes(tmp_path):
    storage = SQLiteStorage(tmp_path / "db.sqlite3")
    storage.insert_job(JobRecord(id="j"))

    async def main():
        log = EventLog(asyncio.get_running_loop(), storage, poll_s=5.0)  # only local wake-ups in time
        worker = threading.Thread(target=_run_job, args=(storage, log.notify))
        follower = asyncio.ensure_future(_collect(log, "j", -1))
        await asyncio.sleep(0.05)
        worker.start()
        seen = await asyncio.wait_for(follower, 30)
        worker.join()
        resumed = [e.seq async for e in log.follow("j", after=20) if e is not None]
        return seen, resumed, await log.wait_closed("j", 0.1), await log.wait_closed("nope", 0.1)

    seen, resumed, closed, unknown = asyncio.run(main())
    assert [e.seq for e in seen] == list(range(24))
    assert [e.type.value for e in seen[:3]] == ["status", "status", "stage"]
    assert [e.data["tokens"] for e in seen[3:23]] == list(range(20))
    assert seen[-1].type is JobEventType.GRAPH and seen[-1].data["graph"]["objects"][0]["label"] == "bed"
    assert resumed == [21, 22, 23] and closed and not unknown
    storage.close()


async def _collect(log: EventLog, job_id: str, after: int) -> list:
    return [e async for e in log.follow(job_id, after) if e is not None]


def test_a_second_connection_follows_by_polling(tmp_path):
    """The writer is another 'process' (its own connection, no notify): the follower polls storage."""
    writer, reader = SQLiteStorage(tmp_path / "db.sqlite3"), SQLiteStorage(tmp_path / "db.sqlite3")
    writer.insert_job(JobRecord(id="j"))

    async def main():
        log = EventLog(asyncio.get_running_loop(), reader, poll_s=0.02)
        follower = asyncio.ensure_future(_collect(log, "j", 0))
        waiter = asyncio.ensure_future(log.wait_closed("j", 30))
        await asyncio.sleep(0.05)
        await asyncio.to_thread(_run_job, writer, None, 5)
        return await asyncio.wait_for(follower, 30), await waiter

    seen, closed = asyncio.run(main())
    assert [e.seq for e in seen] == list(range(1, 9)) and seen[-1].type is JobEventType.GRAPH and closed
    writer.close()
    reader.close()


def test_wait_closed_times_out_for_a_live_job_and_stop_ends_followers(tmp_path):
    storage = SQLiteStorage(tmp_path / "db.sqlite3")
    storage.insert_job(JobRecord(id="j"))

    async def main():
        log = EventLog(asyncio.get_running_loop(), storage, poll_s=0.02)
        timed_out = await log.wait_closed("j", 0.05)
        follower = asyncio.ensure_future(_collect(log, "j", -1))
        await asyncio.sleep(0.05)
        log.stop_followers()
        return timed_out, await asyncio.wait_for(follower, 5)

    timed_out, seen = asyncio.run(main())
    assert not timed_out and [e.data for e in seen] == [{"status": "queued"}]
    storage.close()
