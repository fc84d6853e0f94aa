"""PostgreSQL storage, for several server replicas sharing one database (``graphwrit3r[postgres]``).

The queue is the ``jobs`` table: a worker claims rows with ``SELECT ... FOR UPDATE SKIP LOCKED``
(concurrent claimers never block on, or double-take, a row) and holds each under a lease timed by
the database's clock, so replicas with skewed clocks agree on when a dead replica's job is free.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from psycopg import Connection
from psycopg_pool import ConnectionPool

from graphwrit3r.schemas.api import JobStatus, SceneGraphSummary
from graphwrit3r.schemas.graph import SceneGraph

from .base import GraphSource, IdempotencyHit, JobRecord
from .codec import cancelled, claimed, decode_graph, decode_job, encode_graph, encode_job, expired, summaries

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
"""
UPSERT_JOB = (
    "INSERT INTO jobs (id, status, created_at, body) VALUES (%s, %s, %s, %s) ON CONFLICT (id) DO UPDATE SET"
    " status = excluded.status, created_at = excluded.created_at, body = excluded.body,"
    " lease_owner = CASE WHEN excluded.status = 'running' THEN jobs.lease_owner END,"
    " lease_until = CASE WHEN excluded.status = 'running' THEN jobs.lease_until END,"
    " cancel_requested = CASE WHEN excluded.status IN ('queued', 'running') THEN jobs.cancel_requested"
    " ELSE FALSE END"
)
SCHEMA_LOCK = 0x67773372  # pg_advisory_xact_lock key: replicas starting together create the tables once


def _job_row(job: JobRecord) -> tuple:
    return (job.id, job.status.value, job.created_at, encode_job(job))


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
            db.execute(
                "INSERT INTO graphs (id, created_at, model_name, model_version, object_count, relationship_count,"
                " source, body) VALUES (%s, %s, %s, %s, %s, %s, %s, %s) ON CONFLICT (id) DO UPDATE SET"
                " created_at = excluded.created_at, model_name = excluded.model_name,"
                " model_version = excluded.model_version, object_count = excluded.object_count,"
                " relationship_count = excluded.relationship_count, source = excluded.source, body = excluded.body",
                (graph.id, graph.created_at, graph.model.name, graph.model.version, len(graph.objects),
                 len(graph.relationships), source, encode_graph(graph)),
            )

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
    def put_job(self, job: JobRecord) -> None:
        with self._pool.connection() as db:
            db.execute(UPSERT_JOB, _job_row(job))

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
                db.execute(
                    "UPDATE jobs SET status = 'running', body = %s, lease_owner = %s,"
                    " lease_until = clock_timestamp() + make_interval(secs => %s) WHERE id = %s",
                    (encode_job(job), owner, lease_s, job.id),
                )
        return jobs

    def renew_leases(self, owner: str, job_ids: list[str], lease_s: float) -> set[str]:
        if not job_ids:
            return set()
        with self._pool.connection() as db:
            rows = db.execute(
                "UPDATE jobs SET lease_until = clock_timestamp() + make_interval(secs => %s)"
                " WHERE lease_owner = %s AND status = 'running' AND id = ANY(%s) RETURNING id, cancel_requested",
                (lease_s, owner, job_ids),
            ).fetchall()
        return {r[0] for r in rows if r[1]}

    def requeue_stale(self, max_attempts: int, include_live: bool) -> list[JobRecord]:
        where = "status = 'running'" + ("" if include_live else
                                        " AND (lease_until IS NULL OR lease_until < clock_timestamp())")
        with self._transaction() as db:
            rows = db.execute(f"SELECT id, body FROM jobs WHERE {where} ORDER BY created_at, id"
                              " FOR UPDATE SKIP LOCKED").fetchall()
            jobs = [expired(decode_job(r[0], r[1]), max_attempts) for r in rows]
            for job in jobs:
                db.execute(UPSERT_JOB, _job_row(job))
        return jobs

    def cancel_queued(self, job_id: str) -> JobRecord | None:
        with self._transaction() as db:
            row = db.execute("SELECT id, body FROM jobs WHERE id = %s AND status = 'queued' FOR UPDATE",
                             (job_id,)).fetchone()
            if row is None:
                return None
            job = cancelled(decode_job(row[0], row[1]))
            db.execute(UPSERT_JOB, _job_row(job))
        return job

    def request_cancel(self, job_id: str) -> None:
        with self._pool.connection() as db:
            db.execute("UPDATE jobs SET cancel_requested = TRUE WHERE id = %s AND status = 'running'", (job_id,))

    def close(self) -> None:
        self._pool.close()
