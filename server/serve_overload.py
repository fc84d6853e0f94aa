"""The single server's overload answer for Ray Serve's own 503s.

Serve's HTTP proxy refuses a request itself when a deployment's ``max_queued_requests`` is reached
(or its node is draining): a plain-text 503 without ``Retry-After``, which clients cannot tell from a
crash. This ASGI middleware runs inside the proxy (Serve loads it from
``RAY_SERVE_HTTP_PROXY_CALLBACK_IMPORT_PATH``) and turns those answers into the app's: a JSON error
with a code (``queue_full``, or ``unavailable`` for a draining node) and ``Retry-After``. The app's own
503s are JSON already and pass unchanged, as does every other answer, streamed as it comes.

It imports nothing from Ray, so it is tested without a cluster.
"""

from __future__ import annotations

import os
from typing import Any

import orjson
from starlette.middleware import Middleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

PROXY_CALLBACK_ENV = "RAY_SERVE_HTTP_PROXY_CALLBACK_IMPORT_PATH"
PROXY_CALLBACK = "graphwrit3r.server.serve_overload.proxy_middlewares"  # Serve imports "module.function"
RETRY_AFTER_ENV = "GRAPHWRIT3R_RETRY_AFTER_S"  # the same setting as the app's retry_after_s
MAX_HELD_BYTES = 64 * 1024  # a proxy's refusal is one short line; anything longer is passed on as it is


def _header(headers: list[tuple[bytes, bytes]], name: bytes) -> bytes | None:
    return next((value for key, value in headers if key.lower() == name), None)


def overload_body(proxy_text: str) -> tuple[str, bytes]:
    """The error code and JSON body that stand for a proxy's plain-text 503."""
    code = "queue_full" if "backpressure" in proxy_text.lower() else "unavailable"
    message = ("the server's request queue is full; try again later" if code == "queue_full"
               else "the server is not taking requests now; try again later")
    body = {"error": {"code": code, "message": message, "details": {"reason": proxy_text.strip()[:500]}}}
    return code, orjson.dumps(body)


class ServeOverloadMiddleware:
    """Rewrites non-JSON 503 answers into the app's error format with ``Retry-After``."""

    def __init__(self, app: ASGIApp, retry_after_s: int = 5) -> None:
        self.app = app
        self.retry_after = str(retry_after_s).encode()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        held: dict[str, Any] = {}

        async def send_rewritten(message: Message) -> None:
            if message["type"] == "http.response.start" and message["status"] == 503:
                content_type = _header(message.get("headers", []), b"content-type") or b""
                if not content_type.startswith(b"application/json"):
                    held.update(start=message, body=bytearray())
                    return
            if held and message["type"] == "http.response.body":
                held["body"] += message.get("body", b"")
                if message.get("more_body") and len(held["body"]) <= MAX_HELD_BYTES:
                    return
                if message.get("more_body"):  # not a proxy refusal after all: let it through untouched
                    start, body = held["start"], bytes(held["body"])
                    held.clear()
                    await send(start)
                    await send({"type": "http.response.body", "body": body, "more_body": True})
                    return
                await self._send_overload(held, send)
                held.clear()
                return
            await send(message)

        await self.app(scope, receive, send_rewritten)

    async def _send_overload(self, held: dict[str, Any], send: Send) -> None:
        _, body = overload_body(bytes(held["body"]).decode("utf-8", "replace"))
        drop = {b"content-type", b"content-length", b"retry-after"}
        headers = [(k, v) for k, v in held["start"].get("headers", []) if k.lower() not in drop]
        headers += [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                    (b"retry-after", self.retry_after)]
        await send({"type": "http.response.start", "status": 503, "headers": headers})
        await send({"type": "http.response.body", "body": body})


def proxy_middlewares() -> list[Middleware]:
    """What Serve's proxy calls (named by ``RAY_SERVE_HTTP_PROXY_CALLBACK_IMPORT_PATH``)."""
    return [Middleware(ServeOverloadMiddleware, retry_after_s=int(os.environ.get(RETRY_AFTER_ENV, "5")))]


def install_in_environment(retry_after_s: int) -> None:
    """Before ``ray.init`` starts a local cluster: its proxy inherits these and loads the middleware.
    A cluster started by ``ray start`` needs them in that command's environment instead."""
    os.environ.setdefault(PROXY_CALLBACK_ENV, PROXY_CALLBACK)
    os.environ.setdefault(RETRY_AFTER_ENV, str(retry_after_s))
