"""Optional API-key auth: off unless keys are configured; then every /v1 route needs one.

With ``docs_require_auth`` the API description (``/docs``, ``/redoc``, ``/openapi.json``) needs a
key too, for deployments that do not want to publish their surface.
"""

from __future__ import annotations

import hmac

import orjson
from fastapi import Depends, Request
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from starlette.types import ASGIApp, Receive, Scope, Send

from graphwrit3r.schemas.api import ErrorBody

from .errors import ApiError
from .state import get_state

DOCS_PATHS = frozenset({"/docs", "/docs/oauth2-redirect", "/redoc", "/openapi.json"})
UNAUTHORIZED = ApiError(401, "unauthorized", "a valid API key is required (X-API-Key or Authorization: Bearer)",
                        headers={"WWW-Authenticate": "Bearer"})


def key_is_valid(given: str | None, keys: list[str]) -> bool:
    """Constant-time comparison against every configured key."""
    return given is not None and any(hmac.compare_digest(given.encode(), key.encode()) for key in keys)

api_key_header = APIKeyHeader(name="X-API-Key", auto_error=False, description="An API key, when auth is on.")
bearer = HTTPBearer(auto_error=False, description="An API key as a bearer token, when auth is on.")


def require_api_key(
    request: Request,
    api_key: str | None = Depends(api_key_header),
    credentials: HTTPAuthorizationCredentials | None = Depends(bearer),
) -> None:
    keys = get_state(request).settings.api_keys
    if not keys:
        return
    given = api_key or (credentials.credentials if credentials else None)
    if not key_is_valid(given, keys):
        raise UNAUTHORIZED


class DocsAuthMiddleware:
    """401 on the API description pages without a valid key (FastAPI adds ``/openapi.json`` itself,
    so a route dependency cannot guard it)."""

    def __init__(self, app: ASGIApp, keys: list[str]) -> None:
        self.app = app
        self.keys = keys

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope.get("method") == "OPTIONS" or (
            scope.get("path", "").rstrip("/") not in DOCS_PATHS
        ):
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        given = headers.get(b"x-api-key", b"").decode("latin-1") or None
        scheme, _, token = headers.get(b"authorization", b"").decode("latin-1").partition(" ")
        if given is None and scheme.lower() == "bearer":
            given = token.strip() or None
        if key_is_valid(given, self.keys):
            await self.app(scope, receive, send)
            return
        body = orjson.dumps(ErrorBody(error=UNAUTHORIZED.info()).model_dump(mode="json"))
        await send({"type": "http.response.start", "status": 401,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"www-authenticate", b"Bearer")]})
        await send({"type": "http.response.body", "body": body})
