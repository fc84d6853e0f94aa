"""HTTP content negotiation and conditional requests: ``Accept`` (406) and ``ETag`` / ``If-None-Match`` (304)."""

from __future__ import annotations

import hashlib
from collections.abc import Callable

from fastapi import Request, Response

from .errors import ApiError

JSON = "application/json"
EVENT_STREAM = "text/event-stream"


def _media_ranges(accept: str) -> list[tuple[str, float]]:
    ranges = []
    for item in accept.split(","):
        media, *params = (p.strip() for p in item.split(";"))
        if not media:
            continue
        quality = 1.0
        for param in params:
            name, _, value = param.partition("=")
            if name.strip().lower() == "q":
                try:
                    quality = float(value)
                except ValueError:
                    quality = 0.0
        ranges.append((media.lower(), quality))
    return ranges


def accepts(accept: str | None, media_type: str) -> bool:
    """Whether an ``Accept`` header admits ``media_type`` (no header, or an empty one, admits everything).

    The most specific matching range decides, so ``*/*, application/zip;q=0`` refuses only zip.
    """
    if accept is None or not accept.strip():
        return True
    kind = media_type.split(";")[0].strip().lower()
    major = kind.split("/")[0]
    best: tuple[int, float] | None = None
    for media, quality in _media_ranges(accept):
        if media == kind:
            specificity = 2
        elif media == f"{major}/*":
            specificity = 1
        elif media in ("*/*", "*"):
            specificity = 0
        else:
            continue
        if best is None or specificity > best[0]:
            best = (specificity, quality)
    return best is not None and best[1] > 0


def require_acceptable(request: Request, media_type: str) -> None:
    """406 ``not_acceptable`` unless the client's ``Accept`` admits what this route answers with."""
    accept = request.headers.get("accept")
    if not accepts(accept, media_type):
        raise ApiError(406, "not_acceptable", f"this resource is only available as {media_type}",
                       {"available": [media_type], "accept": accept[:200] if accept else accept})


def acceptable(media_type: str) -> Callable[[Request], None]:
    """A route dependency for :func:`require_acceptable`; it runs before the body is read."""

    def dependency(request: Request) -> None:
        require_acceptable(request, media_type)

    return dependency


accept_json = acceptable(JSON)
accept_event_stream = acceptable(EVENT_STREAM)


def entity_tag(body: bytes) -> str:
    """A weak validator for a representation (weak: gzip may re-encode the bytes on the way out)."""
    return f'W/"{hashlib.sha256(body).hexdigest()[:32]}"'


def _opaque(tag: str) -> str:
    tag = tag.strip()
    return tag[2:] if tag.startswith("W/") else tag


def not_modified(if_none_match: str | None, etag: str) -> bool:
    """``If-None-Match`` by weak comparison (RFC 9110 13.1.2): ``*`` or any listed tag equal to ``etag``."""
    if not if_none_match:
        return False
    if if_none_match.strip() == "*":
        return True
    return _opaque(etag) in {_opaque(t) for t in if_none_match.split(",")}


def conditional_response(request: Request, body: bytes, media_type: str, headers: dict[str, str] | None = None
                         ) -> Response:
    """200 with ``ETag``, or 304 with the same validators when the client's copy is current."""
    etag = entity_tag(body)
    out = {"ETag": etag, "Cache-Control": "private, no-cache", **(headers or {})}
    if not_modified(request.headers.get("if-none-match"), etag):
        return Response(status_code=304, headers={k: v for k, v in out.items() if k != "Content-Disposition"})
    return Response(body, media_type=media_type, headers=out)
