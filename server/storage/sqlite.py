"""SQLite (WAL) storage: one file under the data dir, safe across threads and restarts.

The default for one server process. Leases are kept as on PostgreSQL, so the worker code is the
same, but a restart may take every running job back at once (no other process can hold one).
"""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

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
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    created_at TEXT NOT NULL,
    model_name TEXT NOT NULL,
    model_version TEXT NOT NULL,
    object_count INTEGER NOT NULL,
    relationship_count INTEGER NOT NULL,
    source TEXT NOT NULL,
    body BLOB NOT NULL
);
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    status TEXT NOT NULL,
    created_at TEXT NOT NULL,
    body BLOB NOT NULL
);
CREATE INDEX IF NOT EXISTS jobs_status ON jobs (status, created_at);
CREATE TABLE IF NOT EXISTS idempotency_keys (
    key TEXT PRIMARY KEY,
    fingerprint TEXT NOT NULL,
    job_id TEXT NOT NULL,
    created_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS job_events (
    job_id TEXT NOT NULL,
    seq INTEGER NOT NULL,
    type TEXT NOT NULL,
    data BLOB NOT NULL,
    created_at REAL NOT NULL,
    PRIMARY KEY (job_id, seq)
);
CREATE INDEX IF NOT EXISTS job_events_age ON job_events (created_at);
"""
# columns added after the first release; an older database gains them on open
LEASE_COLUMNS = {
    "lease_owner": "TEXT",
    "lease_until": "REAL",
    "cancel_requested": "INTEGER NOT NULL DEFAULT 0",
    "fence": "INTEGER NOT NULL DEFAULT 0",  # bumped by every claim: a stale claimant's writes are refused
    "event_seq": "INTEGER NOT NULL DEFAULT 0",  # the seq the job's next event gets
}
# a stored record replaces the row's body; the lease survives only while the job stays running
UPSERT_JOB = (
    "INSERT INTO jobs (id, status, created_at, body) VALUES (?, ?, ?, ?) ON CONFLICT (id) DO UPDATE SET"
    " status = excluded.status, created_at = excluded.created_at, body = excluded.body,"
    " lease_owner = CASE WHEN excluded.status = 'running' THEN jobs.lease_owner END,"
    " lease_until = CASE WHEN excluded.status = 'running' THEN jobs.lease_until END,"
    " cancel_requested = CASE WHEN excluded.status IN ('queued', 'running') THEN jobs.cancel_requested ELSE 0 END"
)
# a claimed job's record, written only while the claim (fence) still holds it running
SAVE_CLAIMED = (
    "UPDATE jobs SET status = :status, body = :body,"
    " lease_owner = CASE WHEN :status = 'running' THEN lease_owner END,"
    " lease_until = CASE WHEN :status = 'running' THEN lease_until END,"
    " cancel_requested = CASE WHEN :status IN ('queued', 'running') THEN cancel_requested ELSE 0 END"
    " WHERE id = :id AND fence = :fence AND status = 'running'"
)
INSERT_GRAPH = (
    "INSERT OR REPLACE INTO graphs (id, created_at, model_name, model_version, object_count,"
    " relationship_count, source, body) VALUES (?, ?, ?, ?, ?, ?, ?, ?)"
)


def _graph_row(graph: SceneGraph, source: GraphSource) -> tuple:
    return (graph.id, graph.created_at.isoformat(), graph.model.name, graph.model.version, len(graph.objects),
            len(graph.relationships), source, encode_graph(graph))


def _append(db: sqlite3.Connection, job_id: str, events: Sequence[NewEvent], fence: int | None = None) -> bool:
    """Number and insert ``events`` after the job's last; with ``fence``, only for that running claim."""
    guard, params = ("", ()) if fence is None else (" AND fence = ? AND status = 'running'", (fence,))
    rows = db.execute(f"UPDATE jobs SET event_seq = event_seq + ? WHERE id = ?{guard} RETURNING event_seq",
                      (len(events), job_id, *params)).fetchall()
    if not rows:
        return False
    first, now = rows[0][0] - len(events), time.time()
    db.executemany("INSERT INTO job_events (job_id, seq, type, data, created_at) VALUES (?, ?, ?, ?, ?)",
                   [(job_id, first + i, kind.value, encode_event(data), now) for i, (kind, data) in enumerate(events)])
    return True


class SQLiteStorage:
    """Implements :class:`~graphwrit3r.server.storage.base.Storage` on one SQLite file."""

    shared = False

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None, timeout=30)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(SCHEMA)
        have = {row[1] for row in self._db.execute("PRAGMA table_info(jobs)")}
        for name, kind in LEASE_COLUMNS.items():
            if name not in have:
                self._db.execute(f"ALTER TABLE jobs ADD COLUMN {name} {kind}")

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """One writer at a time (BEGIN IMMEDIATE), so a claim cannot interleave with another."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    # graphs
    def put_graph(self, graph: SceneGraph, source: GraphSource) -> None:
        with self._lock:
            self._db.execute(INSERT_GRAPH, _graph_row(graph, source))

    def get_graph(self, graph_id: str) -> SceneGraph | None:
        with self._lock:
            row = self._db.execute("SELECT body FROM graphs WHERE id = ?", (graph_id,)).fetchone()
        return None if row is None else decode_graph(row[0])

    def delete_graph(self, graph_id: str) -> bool:
        with self._lock:
            return self._db.execute("DELETE FROM graphs WHERE id = ?", (graph_id,)).rowcount > 0

    def list_graphs(self, limit: int, cursor: int | None) -> tuple[list[SceneGraphSummary], int | None]:
        query = (
            "SELECT seq, id, created_at, model_name, model_version, object_count, relationship_count, source"
            " FROM graphs {where} ORDER BY seq DESC LIMIT ?"
        )
        with self._lock:
            if cursor is None:
                rows = self._db.execute(query.format(where=""), (limit + 1,)).fetchall()
            else:
                rows = self._db.execute(query.format(where="WHERE seq < ?"), (cursor, limit + 1)).fetchall()
        return summaries(rows, limit)

    def count_graphs(self) -> int:
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM graphs").fetchone()[0])

    def iter_graphs(self, graph_ids: list[str] | None, limit: int) -> list[SceneGraph]:
        with self._lock:
            if graph_ids is None:
                rows = self._db.execute("SELECT body FROM graphs ORDER BY seq DESC LIMIT ?", (limit,)).fetchall()
            else:
                rows = []
                unique = list(dict.fromkeys(graph_ids))[:limit]
                for start in range(0, len(unique), 500):
                    chunk = unique[start : start + 500]
                    marks = ",".join("?" for _ in chunk)
                    rows += self._db.execute(
                        f"SELECT body FROM graphs WHERE id IN ({marks}) ORDER BY seq DESC", chunk
                    ).fetchall()
        return [decode_graph(r[0]) for r in rows]

    # jobs
    def put_job(self, job: JobRecord, events: Sequence[NewEvent] = ()) -> None:
        with self._transaction() as db:
            db.execute(UPSERT_JOB, (job.id, job.status.value, job.created_at.isoformat(), encode_job(job)))
            if events:
                _append(db, job.id, events)

    def get_job(self, job_id: str) -> JobRecord | None:
        with self._lock:
            row = self._db.execute("SELECT id, body FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return None if row is None else decode_job(row[0], row[1])

    def jobs_with_status(self, statuses: list[JobStatus]) -> list[JobRecord]:
        marks = ",".join("?" for _ in statuses)
        with self._lock:
            rows = self._db.execute(
                f"SELECT id, body FROM jobs WHERE status IN ({marks}) ORDER BY created_at, id",
                [s.value for s in statuses],
            ).fetchall()
        return [decode_job(r[0], r[1]) for r in rows]

    def count_jobs(self, statuses: list[JobStatus]) -> int:
        marks = ",".join("?" for _ in statuses)
        with self._lock:
            row = self._db.execute(f"SELECT COUNT(*) FROM jobs WHERE status IN ({marks})",
                                   [s.value for s in statuses]).fetchone()
        return int(row[0])

    def insert_job(self, job: JobRecord, idempotency_key: str | None = None, fingerprint: str = ""
                   ) -> IdempotencyHit | None:
        with self._transaction() as db:
            if idempotency_key is not None:
                row = db.execute("SELECT job_id, fingerprint FROM idempotency_keys WHERE key = ?",
                                 (idempotency_key,)).fetchone()
                if row is not None:
                    return IdempotencyHit(row[0], row[1])
                db.execute("INSERT INTO idempotency_keys (key, fingerprint, job_id, created_at) VALUES (?, ?, ?, ?)",
                           (idempotency_key, fingerprint, job.id, job.created_at.isoformat()))
            db.execute(UPSERT_JOB, (job.id, job.status.value, job.created_at.isoformat(), encode_job(job)))
            _append(db, job.id, queued_events())
        return None

    def find_idempotency_key(self, key: str) -> IdempotencyHit | None:
        with self._lock:
            row = self._db.execute("SELECT job_id, fingerprint FROM idempotency_keys WHERE key = ?",
                                   (key,)).fetchone()
        return None if row is None else IdempotencyHit(row[0], row[1])

    def claim_jobs(self, owner: str, limit: int, lease_s: float) -> list[JobRecord]:
        with self._transaction() as db:
            rows = db.execute("SELECT id, body FROM jobs WHERE status = 'queued' ORDER BY created_at, id LIMIT ?",
                              (limit,)).fetchall()
            jobs = [claimed(decode_job(r[0], r[1])) for r in rows]
            until = time.time() + lease_s
            for job in jobs:
                job.fence = db.execute(
                    "UPDATE jobs SET status = 'running', body = ?, lease_owner = ?, lease_until = ?,"
                    " fence = fence + 1 WHERE id = ? RETURNING fence", (encode_job(job), owner, until, job.id),
                ).fetchall()[0][0]
                _append(db, job.id, claim_events(job))
        return jobs

    def renew_leases(self, owner: str, leases: dict[str, int], lease_s: float) -> LeaseRenewal:
        cancel, lost = set(), set()
        if not leases:
            return LeaseRenewal()
        with self._transaction() as db:
            until = time.time() + lease_s
            for job_id, fence in leases.items():
                rows = db.execute("UPDATE jobs SET lease_until = ? WHERE id = ? AND fence = ? AND status = 'running'"
                                  " RETURNING cancel_requested", (until, job_id, fence)).fetchall()
                if not rows:
                    lost.add(job_id)
                elif rows[0][0]:
                    cancel.add(job_id)
        return LeaseRenewal(cancel=cancel, lost=lost)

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
        with self._lock:
            row = self._db.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                return None
            rows = self._db.execute("SELECT seq, type, data FROM job_events WHERE job_id = ? AND seq > ?"
                                    " ORDER BY seq LIMIT ?", (job_id, after, limit)).fetchall()
        return EventPage([decode_event(*r) for r in rows], row[0] in FINAL_STATUSES)

    def prune_events(self, older_than_s: float) -> int:
        marks = ",".join("?" for _ in FINAL_STATUSES)
        cutoff = time.time() - older_than_s
        with self._transaction() as db:
            return db.execute(
                "DELETE FROM job_events WHERE job_id IN (SELECT job_id FROM job_events WHERE created_at < ?"
                f" GROUP BY job_id HAVING MAX(created_at) < ?) AND job_id IN (SELECT id FROM jobs WHERE status IN ({marks}))",
                (cutoff, cutoff, *FINAL_STATUSES),
            ).rowcount

    def requeue_stale(self, max_attempts: int, include_live: bool) -> list[JobRecord]:
        where = "status = 'running'" + ("" if include_live else " AND (lease_until IS NULL OR lease_until < ?)")
        with self._transaction() as db:
            rows = db.execute(f"SELECT id, body FROM jobs WHERE {where} ORDER BY created_at, id",
                              () if include_live else (time.time(),)).fetchall()
            jobs = [expired(decode_job(r[0], r[1]), max_attempts) for r in rows]
            for job in jobs:
                db.execute(UPSERT_JOB, (job.id, job.status.value, job.created_at.isoformat(), encode_job(job)))
                _append(db, job.id, expired_events(job))
        return jobs

    def cancel_queued(self, job_id: str) -> JobRecord | None:
        with self._transaction() as db:
            row = db.execute("SELECT id, body FROM jobs WHERE id = ? AND status = 'queued'", (job_id,)).fetchone()
            if row is None:
                return None
            job = cancelled(decode_job(row[0], row[1]))
            db.execute(UPSERT_JOB, (job.id, job.status.value, job.created_at.isoformat(), encode_job(job)))
            _append(db, job.id, final_events(job))
        return job

    def request_cancel(self, job_id: str) -> None:
        with self._lock:
            self._db.execute("UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND status = 'running'", (job_id,))

    def close(self) -> None:
        with self._lock:
            self._db.close()

