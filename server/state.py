"""Everything the routes share, built once per app in the lifespan and reached via ``request.app.state``."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from fastapi import Request

from graphwrit3r.schemas.graph import ModelInfo

from .errors import ApiError
from .events import EventLog
from .jobs import JobService
from .metrics import ServerMetrics
from .settings import ServerSettings
from .storage.base import Storage


@dataclass
class ServerState:
    settings: ServerSettings
    metrics: ServerMetrics
    storage: Storage | None = None
    events: EventLog | None = None
    jobs: JobService | None = None
    model_info: ModelInfo | None = None
    ready: bool = False
    load_error: str | None = field(default=None)
    query_engine: Any = None  # graphwrit3r.model.query.QueryEngine, built on first query
    shutdown_deadline: float = float("inf")  # monotonic time by which in-flight jobs must be done

    def remaining_grace_s(self) -> float:
        """What is left of ``shutdown_grace_s`` since the stop signal (all of it without one)."""
        if self.shutdown_deadline == float("inf"):
            return self.settings.shutdown_grace_s
        return max(0.0, self.shutdown_deadline - time.monotonic())

    def begin_shutdown(self) -> None:
        """Called on SIGTERM/SIGINT, before connections drain: no new work, event streams end."""
        self.shutdown_deadline = min(self.shutdown_deadline, time.monotonic() + self.settings.shutdown_grace_s)
        self.ready = False
        if self.jobs is not None:
            self.jobs.stop_accepting()
        if self.events is not None:
            self.events.stop_followers()


def get_state(request: Request) -> ServerState:
    return request.app.state.graphwrit3r


def get_jobs(request: Request) -> JobService:
    jobs = get_state(request).jobs
    if jobs is None:
        raise ApiError(503, "not_ready", "the server is starting", headers={"Retry-After": "1"})
    return jobs


def get_storage(request: Request) -> Storage:
    storage = get_state(request).storage
    if storage is None:
        raise ApiError(503, "not_ready", "the server is starting", headers={"Retry-After": "1"})
    return storage
