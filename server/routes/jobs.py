"""``/v1/jobs``: poll, follow (server-sent events) and cancel inference jobs."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Header, Path, Request
from fastapi.responses import StreamingResponse

from graphwrit3r.schemas.api import Job, JobEvent, JobEventType, JobStatus

from ..auth import require_api_key
from ..errors import ApiError, error_responses
from ..jobs import JobService
from ..negotiation import accept_event_stream, accept_json
from ..sse import event_stream
from ..state import get_jobs, get_state
from ..storage.base import JobRecord

router = APIRouter(prefix="/v1/jobs", tags=["jobs"], dependencies=[Depends(require_api_key)])

JobId = Path(min_length=1, max_length=128, description="The job id from the upload's answer.")


def _job_or_404(jobs: JobService, job_id: str) -> JobRecord:
    job = jobs.get(job_id)
    if job is None:
        raise ApiError(404, "job_not_found", f"no job {job_id!r}", {"job_id": job_id})
    return job


@router.get("/{job_id}", response_model=Job, summary="A job's status", responses=error_responses(401, 404, 406),
            dependencies=[Depends(accept_json)])
def get_job(job_id: str = JobId, jobs: JobService = Depends(get_jobs)) -> Job:
    return _job_or_404(jobs, job_id).to_api()


@router.delete(
    "/{job_id}",
    response_model=Job,
    summary="Cancel a job",
    description="A queued job is cancelled at once; a running one stops at its next decode step. "
    "Cancelling a finished job changes nothing and returns it.",
    responses=error_responses(401, 404, 406),
    dependencies=[Depends(accept_json)],
)
def cancel_job(job_id: str = JobId, jobs: JobService = Depends(get_jobs)) -> Job:
    return jobs.cancel(job_id).to_api()


def _summary_events(job: JobRecord, request: Request) -> list[JobEvent]:
    """What a client of a finished job whose stored events were pruned gets."""
    events = [JobEvent(seq=0, type=JobEventType.STATUS, data={"status": job.status.value})]
    if job.status is JobStatus.SUCCEEDED and job.graph_id:
        storage = get_state(request).storage
        graph = storage.get_graph(job.graph_id) if storage else None
        if graph is not None:
            events.append(JobEvent(seq=1, type=JobEventType.GRAPH, data={"graph": graph.model_dump(mode="json")}))
    elif job.error is not None:
        events.append(JobEvent(seq=1, type=JobEventType.ERROR,
                               data={"status": job.status.value, "error": job.error.model_dump(mode="json")}))
    return events


@router.get(
    "/{job_id}/events",
    summary="Follow a job as server-sent events",
    description="Events: `status`, `stage`, `progress` ({tokens}), one `object` and one `relationship` per "
    "element as the decoder closes it, then `graph` (the final graph) — or `error` if the job fails or is "
    "cancelled. Each event has an `id` (its seq, rising by one per event of the job); reconnect with "
    "`Last-Event-ID` to resume, on any replica. A `status` event `queued` after `running` means the run was "
    "interrupted and will start again: drop the objects streamed since the last `running`.",
    response_class=StreamingResponse,
    responses={200: {"content": {"text/event-stream": {"schema": {"type": "string"}}}}, **error_responses(401, 404, 406)},
    dependencies=[Depends(accept_event_stream)],
)
def job_events(
    request: Request,
    job_id: str = JobId,
    last_event_id: str | None = Header(default=None, max_length=20, pattern=r"^-?\d+$"),
    jobs: JobService = Depends(get_jobs),
) -> StreamingResponse:
    job = _job_or_404(jobs, job_id)
    after = int(last_event_id) if last_event_id is not None else -1
    stored = jobs.storage.read_events(job_id, -1, 1)
    gone = job.status.is_final and (stored is None or not stored.events)  # pruned, or from an older version
    replay = _summary_events(job, request) if gone else None
    return StreamingResponse(
        event_stream(jobs.events, job_id, after, replay),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
