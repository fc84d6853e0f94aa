"""Ray Serve's own 503s (a full deployment queue, a draining node) answered like the single server: a JSON
error with a code and Retry-After. Tested on the middleware around a stand-in for Serve's proxy, which
refuses the way the proxy does (plain text); Ray itself is not needed."""

from __future__ import annotations

import asyncio
import importlib

import httpx
import pytest
from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.responses import JSONResponse, PlainTextResponse, StreamingResponse
from starlette.routing import Route

from graphwrit3r.server.serve_overload import (
    PROXY_CALLBACK,
    RETRY_AFTER_ENV,
    ServeOverloadMiddleware,
    proxy_middlewares,
)

BACKPRESSURE = "Request dropped due to backpressure (num_queued_requests=64, max_queued_requests=64)."


async def full(request):
    return PlainTextResponse(BACKPRESSURE, status_code=503, headers={"X-Request-ID": "r1"})


async def draining(request):
    return PlainTextResponse("This node is being drained.", status_code=503)


async def app_queue_full(request):  # the app's own answer passes unchanged
    body = {"error": {"code": "queue_full", "message": "3 jobs are waiting", "details": {"max_queue": 3}}}
    return JSONResponse(body, status_code=503, headers={"Retry-After": "9"})


async def events(request):
    async def stream():
        for i in range(3):
            yield f"id: {i}\nevent: progress\ndata: {{}}\n\n"

    return StreamingResponse(stream(), media_type="text/event-stream")


async def long_503(request):  # not a proxy refusal (streamed, long): passed on as it is
    async def stream():
        for _ in range(3):
            yield b"x" * 40_000

    return StreamingResponse(stream(), status_code=503, media_type="text/plain")


async def _async_get(path: str) -> httpx.Response:
    proxy = Starlette(routes=[Route("/full", full), Route("/draining", draining), Route("/app", app_queue_full),
                              Route("/events", events), Route("/long", long_503)],
                      middleware=[Middleware(ServeOverloadMiddleware, retry_after_s=7)])
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=proxy), base_url="http://proxy") as client:
        return await client.get(path)


@pytest.mark.parametrize(("path", "code"), [("/full", "queue_full"), ("/draining", "unavailable")])
def test_the_proxys_plain_503_becomes_a_json_error_with_retry_after(api, path, code):
    response = asyncio.run(_async_get(path))
    error = api.assert_error(response, 503, code)
    assert response.headers["Retry-After"] == "7"
    assert response.headers["content-type"] == "application/json"
    assert int(response.headers["content-length"]) == len(response.content)
    assert error["details"]["reason"] in (BACKPRESSURE, "This node is being drained.")
    if path == "/full":
        assert response.headers["X-Request-ID"] == "r1"  # the proxy's other headers stay


def test_other_answers_pass_unchanged():
    own = asyncio.run(_async_get("/app"))
    assert own.status_code == 503 and own.headers["Retry-After"] == "9"
    assert own.json()["error"] == {"code": "queue_full", "message": "3 jobs are waiting", "details": {"max_queue": 3}}
    stream = asyncio.run(_async_get("/events"))
    assert stream.status_code == 200 and stream.text.count("event: progress") == 3
    long = asyncio.run(_async_get("/long"))
    assert long.status_code == 503 and long.content == b"x" * 120_000 and "Retry-After" not in long.headers


def test_the_proxy_callback_reads_retry_after_from_the_environment(monkeypatch):
    monkeypatch.setenv(RETRY_AFTER_ENV, "11")
    [middleware] = proxy_middlewares()
    assert middleware.cls is ServeOverloadMiddleware and middleware.kwargs == {"retry_after_s": 11}
    module, _, name = PROXY_CALLBACK.rpartition(".")  # Serve imports "package.module.function"
    assert importlib.import_module(module).__dict__[name] is proxy_middlewares
