"""One byte encoding of jobs and graphs, shared by every backend so rows move between them unchanged."""

from __future__ import annotations

from dataclasses import asdict
from datetime import datetime

import orjson

from graphwrit3r.schemas.api import ErrorInfo, JobEvent, JobEventType, JobStatus, SceneGraphSummary
from graphwrit3r.schemas.graph import ModelInfo, SceneGraph
from graphwrit3r.schemas.options import GenerateOptions

from .base import JobRecord, NewEvent, UploadedFile, utc_now

FINAL_STATUSES = tuple(s.value for s in JobStatus if s.is_final)


def _dt(value: str | None) -> datetime | None:
    return datetime.fromisoformat(value) if value else None


def encode_graph(graph: SceneGraph) -> bytes:
    return orjson.dumps(graph.model_dump(mode="json"))


def decode_graph(body: bytes) -> SceneGraph:
    return SceneGraph.model_validate(orjson.loads(body))


def encode_job(job: JobRecord) -> bytes:
    return orjson.dumps(
        {
            "status": job.status.value,
            "options": job.options.model_dump(mode="json", exclude_unset=True),  # as the client set them
            "files": [asdict(f) for f in job.files],
            "stage": job.stage,
            "progress": job.progress,
            "error": job.error.model_dump(mode="json") if job.error else None,
            "graph_id": job.graph_id,
            "created_at": job.created_at.isoformat(),
            "started_at": job.started_at.isoformat() if job.started_at else None,
            "finished_at": job.finished_at.isoformat() if job.finished_at else None,
            "attempts": job.attempts,
        }
    )


def decode_job(job_id: str, body: bytes) -> JobRecord:
    data = orjson.loads(body)
    return JobRecord(
        id=job_id,
        status=JobStatus(data["status"]),
        options=GenerateOptions.model_validate(data["options"]),
        files=[UploadedFile(**f) for f in data["files"]],
        stage=data["stage"],
        progress=data["progress"],
        error=ErrorInfo.model_validate(data["error"]) if data["error"] else None,
        graph_id=data["graph_id"],
        created_at=datetime.fromisoformat(data["created_at"]),
        started_at=_dt(data["started_at"]),
        finished_at=_dt(data["finished_at"]),
        attempts=data["attempts"],
    )


def claimed(job: JobRecord) -> JobRecord:
    """The record a worker stores when it takes a queued job: running, one more attempt."""
    job.status, job.started_at, job.attempts, job.stage = JobStatus.RUNNING, utc_now(), job.attempts + 1, "read"
    job.error, job.finished_at = None, None
    return job


def expired(job: JobRecord, max_attempts: int) -> JobRecord:
    """What a job whose worker stopped renewing its lease becomes: queued again, or failed for good."""
    if job.attempts >= max_attempts:
        job.status, job.finished_at, job.stage = JobStatus.FAILED, utc_now(), None
        job.error = ErrorInfo(
            code="interrupted",
            message=f"the worker running this job stopped, {job.attempts} time(s); giving up",
            details={"attempts": job.attempts},
        )
    else:
        job.status, job.stage, job.started_at = JobStatus.QUEUED, None, None
    return job


def cancelled(job: JobRecord) -> JobRecord:
    job.status, job.finished_at, job.stage = JobStatus.CANCELLED, utc_now(), None
    job.error = ErrorInfo(code="cancelled", message="cancelled by request")
    return job


def summaries(rows: list, limit: int) -> tuple[list[SceneGraphSummary], int | None]:
    """A page of graph summaries from (seq, id, created_at, model, version, objects, relationships, source) rows."""
    items = [
        SceneGraphSummary(
            id=r[1],
            created_at=r[2] if isinstance(r[2], datetime) else datetime.fromisoformat(r[2]),
            model=ModelInfo(name=r[3], version=r[4]),
            object_count=r[5],
            relationship_count=r[6],
            source=r[7],
        )
        for r in rows[:limit]
    ]
    next_cursor = rows[limit - 1][0] if len(rows) > limit else None
    return items, next_cursor


def encode_event(data: dict) -> bytes:
    return orjson.dumps(data)


def decode_event(seq: int, event_type: str, data: bytes) -> JobEvent:
    return JobEvent(seq=seq, type=JobEventType(event_type), data=orjson.loads(data))


def queued_events() -> list[NewEvent]:
    return [(JobEventType.STATUS, {"status": "queued"})]


def claim_events(job: JobRecord) -> list[NewEvent]:
    """What followers see when a worker takes the job: running (which attempt), then reading."""
    return [(JobEventType.STATUS, {"status": "running", "attempt": job.attempts}),
            (JobEventType.STAGE, {"stage": "read"})]


def final_events(job: JobRecord) -> list[NewEvent]:
    """The last event of a job that ended without a graph: its error (none for a success)."""
    if job.error is None:
        return []
    return [(JobEventType.ERROR, {"status": job.status.value, "error": job.error.model_dump(mode="json")})]


def expired_events(job: JobRecord) -> list[NewEvent]:
    """A job taken from a dead worker: queued again (what was streamed of the run is void), or failed."""
    if job.status is JobStatus.QUEUED:
        return [(JobEventType.STATUS, {"status": "queued", "recovered": True})]
    return final_events(job)
