"""Following a job's events: they live in storage, so any server process can serve any job's stream.

Workers append events to the shared storage (numbered per job, in commit order); a follower reads
them from there and resumes after any seq (``Last-Event-ID``), whichever process it reached before.
Events written by this process wake its followers at once; those of other processes (replicas
sharing the database) are seen within ``poll_s``.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import AsyncIterator

from graphwrit3r.schemas.api import JobEvent, JobEventType

from .storage.base import Storage

KEEPALIVE_S = 10.0
PAGE = 500  # events read per query: a long log is streamed in pages, not loaded at once


class EventLog:
    """Thread-safe ``notify``; asyncio ``follow``. ``loop`` is the server's event loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop, storage: Storage, poll_s: float = 0.25) -> None:
        self._loop = loop
        self._storage = storage
        self._poll_s = poll_s
        self._lock = threading.Lock()
        self._waiters: dict[str, set[asyncio.Event]] = {}
        self._stopped = False

    def notify(self, job_id: str) -> None:
        """This process stored new events (or a final status) for the job: wake its followers now."""
        with self._lock:
            waiters = list(self._waiters.get(job_id, ()))
        self._wake(waiters)

    def stop_followers(self) -> None:
        """Server shutdown: end every open event stream so connections close promptly."""
        with self._lock:
            self._stopped = True
            waiters = [w for ws in self._waiters.values() for w in ws]
        self._wake(waiters)

    def _wake(self, waiters: list[asyncio.Event]) -> None:
        for waiter in waiters:
            with contextlib.suppress(RuntimeError):  # loop already closed during shutdown
                self._loop.call_soon_threadsafe(waiter.set)

    @contextlib.contextmanager
    def _waiter(self, job_id: str):
        waiter = asyncio.Event()
        with self._lock:
            self._waiters.setdefault(job_id, set()).add(waiter)
        try:
            yield waiter
        finally:
            with self._lock:
                waiters = self._waiters.get(job_id)
                if waiters is not None:
                    waiters.discard(waiter)
                    if not waiters:
                        del self._waiters[job_id]

    def _expand(self, event: JobEvent) -> JobEvent:
        """Graph events are stored as a reference to the stored graph; clients get the graph itself."""
        if event.type is JobEventType.GRAPH and "graph" not in event.data and "graph_id" in event.data:
            graph = self._storage.get_graph(str(event.data["graph_id"]))
            if graph is not None:
                return event.model_copy(update={"data": {"graph": graph.model_dump(mode="json")}})
        return event

    async def follow(self, job_id: str, after: int = -1) -> AsyncIterator[JobEvent | None]:
        """Yield events with ``seq > after`` until the job is final and all are sent; ``None`` means
        "send a keep-alive". Ends at once for an unknown job."""
        loop = asyncio.get_running_loop()
        with self._waiter(job_id) as waiter:
            quiet_since = loop.time()
            while True:
                waiter.clear()
                page = await asyncio.to_thread(self._storage.read_events, job_id, after, PAGE)
                if page is None:
                    return
                for event in page.events:
                    after = event.seq
                    yield await asyncio.to_thread(self._expand, event)
                if page.final and len(page.events) < PAGE:
                    return  # the status was final before these were read: nothing can follow
                if page.events:
                    quiet_since = loop.time()
                    continue
                if self._stopped:
                    return
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(waiter.wait(), self._poll_s)
                if loop.time() - quiet_since >= KEEPALIVE_S:
                    quiet_since = loop.time()
                    yield None

    async def wait_closed(self, job_id: str, timeout: float) -> bool:
        """True once the job is in a final state within ``timeout``; False for an unknown job."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        with self._waiter(job_id) as waiter:
            while True:
                waiter.clear()
                job = await asyncio.to_thread(self._storage.get_job, job_id)
                if job is None or job.status.is_final:
                    return job is not None
                remaining = deadline - loop.time()
                if remaining <= 0:
                    return False
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(waiter.wait(), min(remaining, self._poll_s))
