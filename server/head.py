"""``HEAD`` wherever ``GET`` exists: FastAPI routes answer GET only, so HEAD runs as GET with the body dropped."""

from __future__ import annotations

import asyncio

from starlette.types import ASGIApp, Message, Receive, Scope, Send


class HeadAsGetMiddleware:
    """Answers ``HEAD`` with exactly the status and headers ``GET`` would send (``Content-Length`` too).

    Once the headers are out, the app is told the client has gone, so a streaming GET (server-sent
    events) stops instead of running on for a client that wants no body.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return
        done = asyncio.Event()

        async def send_headers_only(message: Message) -> None:
            if done.is_set():
                return
            if message["type"] == "http.response.body":
                done.set()
                await send({"type": "http.response.body", "body": b"", "more_body": False})
                return
            await send(message)

        async def receive_until_done() -> Message:
            if done.is_set():
                return {"type": "http.disconnect"}
            incoming = asyncio.ensure_future(receive())
            finished = asyncio.ensure_future(done.wait())
            await asyncio.wait({incoming, finished}, return_when=asyncio.FIRST_COMPLETED)
            if incoming.done():
                finished.cancel()
                return incoming.result()
            incoming.cancel()
            return {"type": "http.disconnect"}

        await self.app({**scope, "method": "GET"}, receive_until_done, send_headers_only)
