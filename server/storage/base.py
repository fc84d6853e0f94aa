"""The storage interface the server depends on, so a server database can replace SQLite.

The job queue lives here too: workers claim queued jobs under a lease they keep renewing, so
several server processes (replicas) can share one database, and a job whose worker died goes
back to the queue when its lease runs out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any, Literal, Protocol

from graphwrit3r.schemas.api import ErrorInfo, Job, JobEvent, JobEventType, JobStatus, SceneGraphSummary
from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.options import GenerateOptions

GraphSource = Literal["inference", "import"]
#: an event to append: its type and payload (the storage numbers it)
NewEvent = tuple[JobEventType, dict[str, Any]]


def utc_now() -> datetime:
    return datetime.now(UTC)


@dataclass
class UploadedFile:
    """One scan the upload streamed to disk, waiting for a worker."""

    modality: Literal["point_cloud", "gaussians"]
    path: str
    filename: str
    size: int


@dataclass
class JobRecord:
    """A job as stored: the public :class:`Job` fields plus what a worker needs to run it."""

    id: str
    status: JobStatus = JobStatus.QUEUED
    options: GenerateOptions = field(default_factory=GenerateOptions)  # validated once, by the route; JSON only in the row
    files: list[UploadedFile] = field(default_factory=list)
    stage: str | None = None
    progress: dict[str, int] = field(default_factory=dict)
    error: ErrorInfo | None = None
    graph_id: str | None = None
    created_at: datetime = field(default_factory=utc_now)
    started_at: datetime | None = None
    finished_at: datetime | None = None
    attempts: int = 0
    #: the claim this record was read under (set by ``claim_jobs``): writes with an older one are refused
    fence: int = 0

    def to_api(self) -> Job:
        return Job(
            id=self.id,
            status=self.status,
            stage=self.stage,
            progress=dict(self.progress),
            error=self.error,
            graph_id=self.graph_id,
            created_at=self.created_at,
            started_at=self.started_at,
            finished_at=self.finished_at,
            attempts=self.attempts,
        )


@dataclass(frozen=True)
class IdempotencyHit:
    """The job an ``Idempotency-Key`` already names, and the fingerprint of the request that made it."""

    job_id: str
    fingerprint: str


@dataclass(frozen=True)
class LeaseRenewal:
    """What a heartbeat learns: jobs whose cancellation was asked, and leases this worker no longer holds."""

    cancel: set[str] = field(default_factory=set)
    lost: set[str] = field(default_factory=set)


@dataclass(frozen=True)
class EventPage:
    """A job's stored events after some seq, and whether the job had reached a final status before
    they were read (then no event can follow the last one returned)."""

    events: list[JobEvent]
    final: bool


class Storage(Protocol):
    """Jobs and graphs. Implementations must be safe to call from several threads."""

    #: True when other processes may run workers on the same data (their leases must be respected).
    shared: bool

    def put_graph(self, graph: SceneGraph, source: GraphSource) -> None: ...

    def get_graph(self, graph_id: str) -> SceneGraph | None: ...

    def delete_graph(self, graph_id: str) -> bool: ...

    def list_graphs(self, limit: int, cursor: int | None) -> tuple[list[SceneGraphSummary], int | None]:
        """Newest first; returns the page and the cursor of the next page (None at the end)."""
        ...

    def count_graphs(self) -> int: ...

    def iter_graphs(self, graph_ids: list[str] | None, limit: int) -> list[SceneGraph]:
        """Up to ``limit`` graphs, newest first; only ``graph_ids`` when given."""
        ...

    def put_job(self, job: JobRecord, events: Sequence[NewEvent] = ()) -> None:
        """Insert or replace the whole record (its lease and fence stay), with ``events`` in the same transaction."""
        ...

    def get_job(self, job_id: str) -> JobRecord | None: ...

    def jobs_with_status(self, statuses: list[JobStatus]) -> list[JobRecord]:
        """Oldest first, so re-queued work keeps its order."""
        ...

    def count_jobs(self, statuses: list[JobStatus]) -> int: ...

    def insert_job(self, job: JobRecord, idempotency_key: str | None = None, fingerprint: str = ""
                   ) -> IdempotencyHit | None:
        """Store a new job and its ``queued`` event; with a key, atomically: when the key is taken,
        store nothing and return it."""
        ...

    def find_idempotency_key(self, key: str) -> IdempotencyHit | None: ...

    def claim_jobs(self, owner: str, limit: int, lease_s: float) -> list[JobRecord]:
        """Take up to ``limit`` queued jobs, oldest first, as running under ``owner``'s lease.

        A job is handed to one claimer only, however many processes claim at once. Each claim gets
        a new ``fence``, and its ``running`` events are appended in the same transaction.
        """
        ...

    def renew_leases(self, owner: str, leases: dict[str, int], lease_s: float) -> LeaseRenewal:
        """Extend the leases of ``leases`` (job id -> fence) that are still this claim's."""
        ...

    def save_claimed(self, job: JobRecord, graph: SceneGraph | None = None, events: Sequence[NewEvent] = (),
                     before_commit: Callable[[], None] | None = None) -> bool:
        """Store a claimed job's record (with its graph and events) in one transaction, only while the
        claim ``job.fence`` still holds it running; False, and nothing written, when it does not (the
        lease expired and the job was re-queued or re-claimed). ``before_commit`` runs inside it."""
        ...

    def append_events(self, job_id: str, events: Sequence[NewEvent], fence: int | None = None) -> bool:
        """Append events, numbered on from the job's last seq; with ``fence``, only while that claim
        holds the job running (else False, nothing written)."""
        ...

    def read_events(self, job_id: str, after: int, limit: int) -> EventPage | None:
        """Up to ``limit`` events with ``seq > after``, oldest first; None for an unknown job."""
        ...

    def prune_events(self, older_than_s: float) -> int:
        """Drop stored events of finished jobs older than this; returns how many went."""
        ...

    def requeue_stale(self, max_attempts: int, include_live: bool) -> list[JobRecord]:
        """Running jobs whose lease expired (every running job with ``include_live``) go back to the
        queue, or fail ``interrupted`` after ``max_attempts``, with their event; returns them as stored."""
        ...

    def cancel_queued(self, job_id: str) -> JobRecord | None:
        """Cancel the job if it is still queued (no worker can claim it meanwhile), with its error
        event; None otherwise."""
        ...

    def request_cancel(self, job_id: str) -> None:
        """Flag a running job so the worker holding it stops at its next lease renewal."""
        ...

    def close(self) -> None: ...
