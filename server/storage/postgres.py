"""PostgreSQL storage, for several server replicas sharing one database (``graphwrit3r[postgres]``).

The queue is the ``jobs`` table: a worker claims rows with ``SELECT ... FOR UPDATE SKIP LOCKED``
(concurrent claimers never block on, or double-take, a row) and holds each under a lease timed by
the database's clock, so replicas with skewed clocks agree on when a dead replica's job is free.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

from psycopg import Connection
from psycopg_pool import ConnectionPool

from graphwrit3r.schemas.api import JobStatus, SceneGraphSummary
from graphwrit3r.schemas.graph import SceneGraph

from .base import EventPage, GraphSource, IdempotencyHit, JobRecord, LeaseRenewal, NewEvent
from .codec import (
    FINAL_STATUSES,
    cancelled,
    claim_events,
    claimed,
    decode_event,
    decode_graph,
    decode_job,
    encode_event,
    encode_graph,
    encode_job,
    expired,
    expired_events,
    final_events,
    queued_events,
    summaries,
)

SCHEMA = """
CREATE TABLE IF NOT EXISTS graphs (
    seq BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    id TEXT NOT NULL UNIQUE,
    created_at TIMESTAMPTZ NOT NULL,
    model_name TEXT NOT NULL,
    model_version TEXT NOT NULL,
    object_count INTEGER NOT NULL,
    relationship_count INTEGER NOT NULL,
    source TEXT NOT NULL,
    body BYTEA NOT NULL
);
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    status TEXT NOT NULL,
    created_at TIMESTAMPTZ NOT NULL,
    body BYTEA NOT NULL,
    lease_owner TEXT,
    lease_until TIMESTAMPTZ,
    cancel_requested BOOLEAN NOT NULL DEFAULT FALSE
);
CREATE INDEX IF NOT EXISTS jobs_status ON jobs (status, created_at);
CREATE TABLE IF NOT EXISTS idempotency_keys (
    key TEXT PRIMARY KEY,
    fingerprint TEXT NOT NULL,
    job_id TEXT NOT NULL,
    created_at TIMESTAMPTZ NOT NULL
);
ALTER TABLE jobs ADD COLUMN IF NOT EXISTS fence BIGINT NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN IF NOT EXISTS event_seq BIGINT NOT NULL DEFAULT 0;
CREATE TABLE IF NOT EXISTS job_events (
    job_id TEXT NOT NULL,
    seq BIGINT NOT NULL,
    type TEXT NOT NULL,
    data BYTEA NOT NULL,
    created_at TIMESTAMPTZ NOT NULL DEFAULT clock_timestamp(),
    PRIMARY KEY (job_id, seq)
);
CREATE INDEX IF NOT EXISTS job_events_age ON job_events (created_at);
"""
# fence: bumped by every claim, so a stale claimant's writes are refused; event_seq: the next event's seq
UPSERT_JOB = (
    "INSERT INTO jobs (id, status, created_at, body) VALUES (%s, %s, %s, %s) ON CONFLICT (id) DO UPDATE SET"
    " status = excluded.status, created_at = excluded.created_at, body = excluded.body,"
    " lease_owner = CASE WHEN excluded.status = 'running' THEN jobs.lease_owner END,"
    " lease_until = CASE WHEN excluded.status = 'running' THEN jobs.lease_until END,"
    " cancel_requested = CASE WHEN excluded.status IN ('queued', 'running') THEN jobs.cancel_requested"
    " ELSE FALSE END"
)
SAVE_CLAIMED = (
    "UPDATE jobs SET status = %(status)s, body = %(body)s,"
    " lease_owner = CASE WHEN %(status)s = 'running' THEN lease_owner END,"
    " lease_until = CASE WHEN %(status)s = 'running' THEN lease_until END,"
    " cancel_requested = CASE WHEN %(status)s IN ('queued', 'running') THEN cancel_requested ELSE FALSE END"
    " WHERE id = %(id)s AND fence = %(fence)s AND status = 'running'"
)
INSERT_GRAPH = (
    "INSERT INTO graphs (id, created_at, model_name, model_version, object_count, relationship_count,"
    " source, body) VALUES (%s, %s, %s, %s, %s, %s, %s, %s) ON CONFLICT (id) DO UPDATE SET"
    " created_at = excluded.created_at, model_name = excluded.model_name,"
    " model_version = excluded.model_version, object_count = excluded.object_count,"
    " relationship_count = excluded.relationship_count, source = excluded.source, body = excluded.body"
)
SCHEMA_LOCK = 0x67773372  # pg_advisory_xact_lock key: replicas starting together create the tables once


def _job_row(job: JobRecord) -> tuple:
    return (job.id, job.status.value, job.created_at, encode_job(job))


def _graph_row(graph: SceneGraph, source: GraphSource) -> tuple:
    return (graph.id, graph.created_at, graph.model.name, graph.model.version, len(graph.objects),
            len(graph.relationships), source, encode_graph(graph))


def _append(db: Connection, job_id: str, events: Sequence[NewEvent], fence: int | None = None) -> bool:
    """Number and insert ``events`` after the job's last; with ``fence``, only for that running claim.

    The counter's row lock orders concurrent appenders, so seqs commit in order for each job."""
    guard, params = ("", ()) if fence is None else (" AND fence = %s AND status = 'running'", (fence,))
    row = db.execute(f"UPDATE jobs SET event_seq = event_seq + %s WHERE id = %s{guard} RETURNING event_seq",
                     (len(events), job_id, *params)).fetchone()
    if row is None:
        return False
    first = row[0] - len(events)
    if events:
        with db.cursor() as cur:
            cur.executemany("INSERT INTO job_events (job_id, seq, type, data) VALUES (%s, %s, %s, %s)",
                            [(job_id, first + i, kind.value, encode_event(data))
                             for i, (kind, data) in enumerate(events)])
    return True


class PostgresStorage:
    """Implements :class:`~graphwrit3r.server.storage.base.Storage` on a PostgreSQL database."""

    shared = True

    def __init__(self, url: str, min_size: int = 1, max_size: int = 8) -> None:
        self._pool = ConnectionPool(url, min_size=min_size, max_size=max_size, open=True,
                                    kwargs={"autocommit": True})
        self._pool.wait(timeout=30)
        with self._transaction() as db:
            db.execute("SELECT pg_advisory_xact_lock(%s)", (SCHEMA_LOCK,))
            db.execute(SCHEMA)

    @contextmanager
    def _transaction(self) -> Iterator[Connection]:
        with self._pool.connection() as db, db.transaction():
            yield db

    # graphs
    def put_graph(self, graph: SceneGraph, source: GraphSource) -> None:
        with self._pool.connection() as db:
            db.execute(INSERT_GRAPH, _graph_row(graph, source))

    def get_graph(self, graph_id: str) -> SceneGraph | None:
        with self._pool.connection() as db:
            row = db.execute("SELECT body FROM graphs WHERE id = %s", (graph_id,)).fetchone()
        return None if row is None else decode_graph(row[0])

    def delete_graph(self, graph_id: str) -> bool:
        with self._pool.connection() as db:
            return db.execute("DELETE FROM graphs WHERE id = %s", (graph_id,)).rowcount > 0

    def list_graphs(self, limit: int, cursor: int | None) -> tuple[list[SceneGraphSummary], int | None]:
        columns = "seq, id, created_at, model_name, model_version, object_count, relationship_count, source"
        with self._pool.connection() as db:
            if cursor is None:
                rows = db.execute(f"SELECT {columns} FROM graphs ORDER BY seq DESC LIMIT %s", (limit + 1,)).fetchall()
            else:
                rows = db.execute(f"SELECT {columns} FROM graphs WHERE seq < %s ORDER BY seq DESC LIMIT %s",
                                  (cursor, limit + 1)).fetchall()
        return summaries(rows, limit)

    def count_graphs(self) -> int:
        with self._pool.connection() as db:
            return int(db.execute("SELECT COUNT(*) FROM graphs").fetchone()[0])

    def iter_graphs(self, graph_ids: list[str] | None, limit: int) -> list[SceneGraph]:
        with self._pool.connection() as db:
            if graph_ids is None:
                rows = db.execute("SELECT body FROM graphs ORDER BY seq DESC LIMIT %s", (limit,)).fetchall()
            else:
                unique = list(dict.fromkeys(graph_ids))[:limit]
                rows = db.execute("SELECT body FROM graphs WHERE id = ANY(%s) ORDER BY seq DESC",
                                  (unique,)).fetchall()
        return [decode_graph(r[0]) for r in rows]

    # jobs
    def put_job(self, job: JobRecord, events: Sequence[NewEvent] = ()) -> None:
        with self._transaction() as db:
            db.execute(UPSERT_JOB, _job_row(job))
            if events:
                _append(db, job.id, events)

    def get_job(self, job_id: str) -> JobRecord | None:
        with self._pool.connection() as db:
            row = db.execute("SELECT id, body FROM jobs WHERE id = %s", (job_id,)).fetchone()
        return None if row is None else decode_job(row[0], row[1])

    def jobs_with_status(self, statuses: list[JobStatus]) -> list[JobRecord]:
        with self._pool.connection() as db:
            rows = db.execute("SELECT id, body FROM jobs WHERE status = ANY(%s) ORDER BY created_at, id",
                              ([s.value for s in statuses],)).fetchall()
        return [decode_job(r[0], r[1]) for r in rows]

    def count_jobs(self, statuses: list[JobStatus]) -> int:
        with self._pool.connection() as db:
            row = db.execute("SELECT COUNT(*) FROM jobs WHERE status = ANY(%s)",
                             ([s.value for s in statuses],)).fetchone()
        return int(row[0])

    def insert_job(self, job: JobRecord, idempotency_key: str | None = None, fingerprint: str = ""
                   ) -> IdempotencyHit | None:
        with self._transaction() as db:
            if idempotency_key is not None:
                taken = db.execute(
                    "INSERT INTO idempotency_keys (key, fingerprint, job_id, created_at) VALUES (%s, %s, %s, %s)"
                    " ON CONFLICT (key) DO NOTHING RETURNING key",
                    (idempotency_key, fingerprint, job.id, job.created_at),
                ).fetchone() is None
                if taken:
                    row = db.execute("SELECT job_id, fingerprint FROM idempotency_keys WHERE key = %s",
                                     (idempotency_key,)).fetchone()
                    return IdempotencyHit(row[0], row[1])
            db.execute(UPSERT_JOB, _job_row(job))
            _append(db, job.id, queued_events())
        return None

    def find_idempotency_key(self, key: str) -> IdempotencyHit | None:
        with self._pool.connection() as db:
            row = db.execute("SELECT job_id, fingerprint FROM idempotency_keys WHERE key = %s", (key,)).fetchone()
        return None if row is None else IdempotencyHit(row[0], row[1])

    def claim_jobs(self, owner: str, limit: int, lease_s: float) -> list[JobRecord]:
        with self._transaction() as db:
            rows = db.execute(
                "SELECT id, body FROM jobs WHERE status = 'queued' ORDER BY created_at, id LIMIT %s"
                " FOR UPDATE SKIP LOCKED", (limit,),
            ).fetchall()
            jobs = [claimed(decode_job(r[0], r[1])) for r in rows]
            for job in jobs:
                job.fence = db.execute(
                    "UPDATE jobs SET status = 'running', body = %s, lease_owner = %s, fence = fence + 1,"
                    " lease_until = clock_timestamp() + make_interval(secs => %s) WHERE id = %s RETURNING fence",
                    (encode_job(job), owner, lease_s, job.id),
                ).fetchone()[0]
                _append(db, job.id, claim_events(job))
        return jobs

    def renew_leases(self, owner: str, leases: dict[str, int], lease_s: float) -> LeaseRenewal:
        if not leases:
            return LeaseRenewal()
        with self._pool.connection() as db:
            rows = db.execute(
                "UPDATE jobs SET lease_until = clock_timestamp() + make_interval(secs => %s)"
                " FROM unnest(%s::text[], %s::bigint[]) AS held (id, fence)"
                " WHERE jobs.id = held.id AND jobs.fence = held.fence AND jobs.status = 'running'"
                " RETURNING jobs.id, jobs.cancel_requested",
                (lease_s, list(leases), list(leases.values())),
            ).fetchall()
        return LeaseRenewal(cancel={r[0] for r in rows if r[1]}, lost=set(leases) - {r[0] for r in rows})

    def save_claimed(self, job: JobRecord, graph: SceneGraph | None = None, events: Sequence[NewEvent] = (),
                     before_commit: Callable[[], None] | None = None) -> bool:
        with self._transaction() as db:
            written = db.execute(SAVE_CLAIMED, {"status": job.status.value, "body": encode_job(job), "id": job.id,
                                                "fence": job.fence}).rowcount
            if not written:
                return False
            if graph is not None:
                db.execute(INSERT_GRAPH, _graph_row(graph, "inference"))
            if events:
                _append(db, job.id, events)
            if before_commit is not None:
                before_commit()
        return True

    def append_events(self, job_id: str, events: Sequence[NewEvent], fence: int | None = None) -> bool:
        with self._transaction() as db:
            return _append(db, job_id, events, fence)

    def read_events(self, job_id: str, after: int, limit: int) -> EventPage | None:
        with self._pool.connection() as db:
            # the status first: a final status read here was committed with its last events
            row = db.execute("SELECT status FROM jobs WHERE id = %s", (job_id,)).fetchone()
            if row is None:
                return None
            rows = db.execute("SELECT seq, type, data FROM job_events WHERE job_id = %s AND seq > %s"
                              " ORDER BY seq LIMIT %s", (job_id, after, limit)).fetchall()
        return EventPage([decode_event(*r) for r in rows], row[0] in FINAL_STATUSES)

    def prune_events(self, older_than_s: float) -> int:
        with self._pool.connection() as db:
            return db.execute(
                "DELETE FROM job_events WHERE job_id IN (SELECT job_id FROM job_events"
                " WHERE created_at < clock_timestamp() - make_interval(secs => %s) GROUP BY job_id"
                " HAVING MAX(created_at) < clock_timestamp() - make_interval(secs => %s))"
                " AND job_id IN (SELECT id FROM jobs WHERE status = ANY(%s))",
                (older_than_s, older_than_s, list(FINAL_STATUSES)),
            ).rowcount

    def requeue_stale(self, max_attempts: int, include_live: bool) -> list[JobRecord]:
        where = "status = 'running'" + ("" if include_live else
                                        " AND (lease_until IS NULL OR lease_until < clock_timestamp())")
        with self._transaction() as db:
            rows = db.execute(f"SELECT id, body FROM jobs WHERE {where} ORDER BY created_at, id"
                              " FOR UPDATE SKIP LOCKED").fetchall()
            jobs = [expired(decode_job(r[0], r[1]), max_attempts) for r in rows]
            for job in jobs:
                db.execute(UPSERT_JOB, _job_row(job))
                _append(db, job.id, expired_events(job))
        return jobs

    def cancel_queued(self, job_id: str) -> JobRecord | None:
        with self._transaction() as db:
            row = db.execute("SELECT id, body FROM jobs WHERE id = %s AND status = 'queued' FOR UPDATE",
                             (job_id,)).fetchone()
            if row is None:
                return None
            job = cancelled(decode_job(row[0], row[1]))
            db.execute(UPSERT_JOB, _job_row(job))
            _append(db, job.id, final_events(job))
        return job

    def request_cancel(self, job_id: str) -> None:
        with self._pool.connection() as db:
            db.execute("UPDATE jobs SET cancel_requested = TRUE WHERE id = %s AND status = 'running'", (job_id,))

    def close(self) -> None:
        self._pool.close()
