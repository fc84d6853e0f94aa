"""Typed client errors. Each carries a stable ``code`` so callers branch on it, never on text.

Server errors keep the server's own ``{"error": {"code", "message", "details"}}`` fields; errors
the client itself detects (no connection, a timeout, an unreadable answer) get client codes.
"""

from __future__ import annotations

from typing import Any

# Client-side codes (the server's codes pass through unchanged).
CONNECTION_FAILED = "connection_failed"
TIMEOUT = "timeout"
BAD_RESPONSE = "bad_response"
INVALID_INPUT = "invalid_input"


class GraphWriterError(Exception):
    """Base of every client error. ``status`` is the HTTP status when there was an answer."""

    def __init__(
        self, code: str, message: str, details: dict[str, Any] | None = None, status: int | None = None
    ) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message
        self.details = details or {}
        self.status = status


class ServerError(GraphWriterError):
    """The server answered with an error body (4xx/5xx)."""


class NotFoundError(ServerError):
    """404: no such job or scene graph."""


class JobFailedError(GraphWriterError):
    """The job ended ``failed`` or ``cancelled``; ``code`` is the job's error code."""

    def __init__(self, job_id: str, code: str, message: str, details: dict[str, Any] | None = None) -> None:
        super().__init__(code, message, details)
        self.job_id = job_id


class TransportError(GraphWriterError):
    """No usable answer: the server is unreachable, too slow, or spoke something else."""
