"""Uvicorn's h11 protocol with the project's JSON error body on the 400s it answers by itself.

A request line or header block over ``h11_max_incomplete_event_size``, or bytes that are not
HTTP, never reach the app: uvicorn answers them with a plain-text 400. This keeps that answer
(and the closed connection) but in the one error shape every other answer uses.
"""

from __future__ import annotations

import h11
import orjson
from uvicorn.protocols.http.h11_impl import H11Protocol

from graphwrit3r.schemas.api import ErrorBody, ErrorInfo

MAX_REQUEST_HEAD_BYTES = 16 * 1024  # request line plus headers: h11 default, passed to uvicorn explicitly

BAD_REQUEST_BODY = orjson.dumps(ErrorBody(error=ErrorInfo(
    code="bad_request",
    message="invalid HTTP request: malformed, or its request line and headers exceed "
            f"{MAX_REQUEST_HEAD_BYTES} bytes",
    details={"max_request_head_bytes": MAX_REQUEST_HEAD_BYTES},
)).model_dump(mode="json"))


class JsonErrorH11Protocol(H11Protocol):
    """``H11Protocol`` whose protocol-level 400 is ``{"error": {"code": "bad_request", ...}}``."""

    def send_400_response(self, msg: str) -> None:
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(BAD_REQUEST_BODY)).encode()),
                   (b"connection", b"close")]
        for event in (h11.Response(status_code=400, headers=headers, reason=b"Bad Request"),
                      h11.Data(data=BAD_REQUEST_BODY), h11.EndOfMessage()):
            self.transport.write(self.conn.send(event))
        self.transport.close()
