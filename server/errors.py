"""One error shape everywhere: ``{"error": {"code", "message", "details"}}``.

Routes raise :class:`ApiError`; the handlers here also translate the readers' ``ScanFormatError``,
FastAPI's own validation errors, unknown routes and anything unexpected into that shape.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request, Response
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from graphwrit3r.model.io.errors import ScanErrorCode
from graphwrit3r.model.io.types import ScanFormatError
from graphwrit3r.schemas.api import ErrorBody, ErrorInfo

from .responses import FastJSONResponse

log = logging.getLogger("graphwrit3r.server")

# Reader codes with their own HTTP status; every other ScanFormatError code is 422 (the one such map:
# the readers know error codes, only the server knows HTTP).
SCAN_ERROR_STATUS: dict[str, int] = {ScanErrorCode.UNKNOWN_FORMAT.value: 415, ScanErrorCode.FILE_TOO_LARGE.value: 413}

STATUS_CODES: dict[int, str] = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    406: "not_acceptable",
    408: "request_timeout",
    409: "conflict",
    413: "payload_too_large",
    415: "unsupported_media_type",
    422: "invalid_request",
    429: "too_many_requests",
    500: "internal_error",
    501: "not_implemented",
    503: "unavailable",
    504: "timeout",
}


class ErrorResponse(ErrorBody):
    """The body of every error answer: ``{"error": {"code", "message", "details"}}``."""


class ApiError(Exception):
    """An error a route answers with; ``code`` is stable, ``message`` is for people."""

    def __init__(
        self,
        status: int,
        code: str,
        message: str,
        details: dict[str, Any] | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(f"{code}: {message}")
        self.status = status
        self.code = code
        self.message = message
        self.details = details or {}
        self.headers = headers or {}

    def info(self) -> ErrorInfo:
        return ErrorInfo(code=self.code, message=self.message, details=_jsonable(self.details))


class UploadAborted(Exception):
    """The client went away before its upload ended: logged as a client abort (499), not a server error."""

    def __init__(self, received: int) -> None:
        super().__init__(f"client disconnected after {received} bytes")
        self.received = received


def scan_error_to_api(exc: ScanFormatError) -> ApiError:
    return ApiError(SCAN_ERROR_STATUS.get(exc.code, 422), exc.code, exc.message, dict(exc.details))


def error_response(status: int, info: ErrorInfo, headers: dict[str, str] | None = None) -> FastJSONResponse:
    return FastJSONResponse(ErrorBody(error=info).model_dump(mode="json"), status_code=status, headers=headers)


def _jsonable(value: Any) -> Any:
    """Details must always serialise; anything exotic becomes its repr rather than a 500."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return repr(value)


def _validation_details(exc: RequestValidationError) -> dict[str, Any]:
    problems = []
    for err in exc.errors()[:50]:
        problems.append({"loc": [str(p) for p in err.get("loc", ())], "msg": str(err.get("msg", ""))})
    return {"errors": problems}


async def _api_error(_: Request, exc: ApiError) -> FastJSONResponse:
    return error_response(exc.status, exc.info(), exc.headers)


async def _scan_error(request: Request, exc: ScanFormatError) -> FastJSONResponse:
    return await _api_error(request, scan_error_to_api(exc))


async def _validation_error(_: Request, exc: RequestValidationError) -> FastJSONResponse:
    info = ErrorInfo(code="invalid_request", message="request failed validation", details=_validation_details(exc))
    return error_response(422, info)


async def _http_error(_: Request, exc: StarletteHTTPException) -> FastJSONResponse:
    code = STATUS_CODES.get(exc.status_code, "http_error")
    message = exc.detail if isinstance(exc.detail, str) else code.replace("_", " ")
    return error_response(exc.status_code, ErrorInfo(code=code, message=message), dict(exc.headers or {}))


CLIENT_CLOSED_REQUEST = 499  # nginx's status for a client that went away: counted, never sent


async def _client_gone(_: Request, exc: UploadAborted) -> Response:
    """Not a server error: INFO, and 499 in the access log and metrics (the client reads nothing)."""
    log.info("client disconnected during the upload", extra={"received_bytes": exc.received})
    return Response(status_code=CLIENT_CLOSED_REQUEST)


async def _unexpected(_: Request, exc: Exception) -> FastJSONResponse:
    log.exception("unhandled error", exc_info=exc)
    return error_response(500, ErrorInfo(code="internal_error", message="internal server error"))


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ApiError, _api_error)  # type: ignore[arg-type]
    app.add_exception_handler(ScanFormatError, _scan_error)  # type: ignore[arg-type]
    app.add_exception_handler(RequestValidationError, _validation_error)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, _http_error)  # type: ignore[arg-type]
    app.add_exception_handler(UploadAborted, _client_gone)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, _unexpected)


ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    status: {"model": ErrorResponse, "description": code.replace("_", " ")}
    for status, code in STATUS_CODES.items()
    if status in (401, 404, 413, 415, 422, 429, 503, 504)
}


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses=`` entries for the error statuses a route can answer."""
    return {s: {"model": ErrorResponse, "description": STATUS_CODES[s].replace("_", " ")} for s in statuses}
