"""The API's calls as plain data, shared by the sync and async clients.

Each public client method builds a :class:`Call` here (method, path, body, how to read the
answer) and hands it to its transport, so the two clients cannot drift apart on the wire format.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar
from urllib.parse import quote

import httpx
import orjson
from pydantic import BaseModel, ValidationError

from graphwrit3r.schemas import GenerateOptions, SceneGraph
from graphwrit3r.schemas.api import (
    API_PREFIX,
    ErrorBody,
    Health,
    Job,
    JobAccepted,
    JobEvent,
    JobEventType,
    Readiness,
    SceneGraphImported,
    SceneGraphPage,
)
from graphwrit3r.schemas.query import QueryRequest, QueryResult, SearchRequest, SearchResult

from .errors import BAD_RESPONSE, INVALID_INPUT, GraphWriterError, NotFoundError, ServerError
from .lenient import parse_json
from .sse import SseDecoder, SseLineSplitter, SseMessage

T = TypeVar("T")
M = TypeVar("M", bound=BaseModel)

# ``?format=`` values of GET /v1/scene-graphs/{id}; "json" means our own schema (no parameter).
EXPORT_FORMATS: tuple[str, ...] = ("json", "3dssg", "spark-dsg", "graphml", "glb")
EXPORT_SUFFIXES: dict[str, str] = {
    "json": ".json", "3dssg": ".3dssg.zip", "spark-dsg": ".sparkdsg.json", "graphml": ".graphml", "glb": ".glb",
}
ERROR_TEXT_CHARS = 500


@dataclass
class Call(Generic[T]):
    """One HTTP request and the function that turns its answer into a typed result."""

    method: str
    path: str
    parse: Callable[[httpx.Response], T]
    params: dict[str, Any] = field(default_factory=dict)
    json: Any = None
    data: dict[str, str] | None = None
    files: list[Any] | None = None
    expect: tuple[int, ...] = (200,)


def _segment(value: str) -> str:
    if not isinstance(value, str) or not value:
        raise GraphWriterError(INVALID_INPUT, f"an id must be a non-empty string, got {value!r}")
    return quote(value, safe="")


def raise_for_error(response: httpx.Response, expect: tuple[int, ...] = (200,)) -> None:
    """Raise the typed error for a non-success answer, keeping the server's code and details."""
    if response.status_code in expect:
        return
    if response.status_code < 400:
        if 200 <= response.status_code < 300:
            return
        raise ServerError(BAD_RESPONSE, f"unexpected HTTP {response.status_code}", status=response.status_code)
    try:
        info = ErrorBody.model_validate_json(response.content).error
        code, message, details = info.code, info.message, info.details
    except ValidationError:
        code = f"http_{response.status_code}"
        message = response.text[:ERROR_TEXT_CHARS] or response.reason_phrase
        details = {}
    cls = NotFoundError if response.status_code == 404 else ServerError
    raise cls(code, message, details, status=response.status_code)


def model_parser(model: type[M], expect: tuple[int, ...] = (200,)) -> Callable[[httpx.Response], M]:
    def parse(response: httpx.Response) -> M:
        raise_for_error(response, expect)
        try:
            return parse_json(model, response.content)
        except ValidationError as exc:
            raise GraphWriterError(
                BAD_RESPONSE, f"answer is not a valid {model.__name__}", {"errors": exc.errors()[:5]},
                status=response.status_code,
            ) from exc

    return parse


def _bytes(response: httpx.Response) -> bytes:
    raise_for_error(response)
    return response.content


def _nothing(response: httpx.Response) -> None:
    raise_for_error(response, (200, 202, 204))


def options_json(options: GenerateOptions | dict[str, Any] | None) -> str | None:
    """The ``options`` form field: validated here so a bad option fails before any upload."""
    if options is None:
        return None
    try:
        model = options if isinstance(options, GenerateOptions) else GenerateOptions.model_validate(options)
    except ValidationError as exc:
        raise GraphWriterError(INVALID_INPUT, "invalid options", {"errors": exc.errors()[:5]}) from exc
    return model.model_dump_json(exclude_defaults=True)


def _request_model(model: type[M], value: M | dict[str, Any] | str, text_field: str = "text") -> M:
    if isinstance(value, model):
        return value
    try:
        if isinstance(value, str):
            return model.model_validate({text_field: value})
        return model.model_validate(value)
    except ValidationError as exc:
        raise GraphWriterError(INVALID_INPUT, f"invalid {model.__name__}", {"errors": exc.errors()[:5]}) from exc


# --------------------------------------------------------------------------- the calls


def health() -> Call[Health]:
    return Call("GET", "/healthz", model_parser(Health))


def ready() -> Call[Readiness]:
    return Call("GET", "/readyz", model_parser(Readiness, (200, 503)))


def submit(files: list[Any], options: str | None) -> Call[JobAccepted]:
    data = {"options": options} if options is not None else None
    return Call(
        "POST", f"{API_PREFIX}/scene-graphs", model_parser(JobAccepted, (202, 200, 201)),
        data=data, files=files, expect=(202,),
    )


def _graph_or_wait_timeout(response: httpx.Response) -> SceneGraph:
    """A ``?wait=true`` answer: the graph, or 202 (still running at the server's timeout) as ``wait_timeout``."""
    if response.status_code == 202:
        accepted = parse_json(JobAccepted, response.content)
        raise ServerError("wait_timeout", "the server stopped waiting; the job keeps running",
                          {"job_id": accepted.job_id, "status_url": accepted.status_url}, status=202)
    return model_parser(SceneGraph, (200, 201))(response)


def submit_and_wait(files: list[Any], options: str | None) -> Call[SceneGraph]:
    data = {"options": options} if options is not None else None
    return Call(
        "POST", f"{API_PREFIX}/scene-graphs", _graph_or_wait_timeout,
        params={"wait": "true"}, data=data, files=files,
    )


def get_job(job_id: str) -> Call[Job]:
    return Call("GET", f"{API_PREFIX}/jobs/{_segment(job_id)}", model_parser(Job))


def cancel_job(job_id: str) -> Call[Job]:
    return Call("DELETE", f"{API_PREFIX}/jobs/{_segment(job_id)}", model_parser(Job, (200, 202)))


def events_path(job_id: str) -> str:
    return f"{API_PREFIX}/jobs/{_segment(job_id)}/events"


def get_graph(graph_id: str) -> Call[SceneGraph]:
    return Call("GET", f"{API_PREFIX}/scene-graphs/{_segment(graph_id)}", model_parser(SceneGraph))


def export_graph(graph_id: str, fmt: str) -> Call[bytes]:
    if fmt not in EXPORT_FORMATS:
        raise GraphWriterError(INVALID_INPUT, f"format must be one of {', '.join(EXPORT_FORMATS)}, not {fmt!r}")
    params = {} if fmt == "json" else {"format": fmt}
    return Call("GET", f"{API_PREFIX}/scene-graphs/{_segment(graph_id)}", _bytes, params=params)


def delete_graph(graph_id: str) -> Call[None]:
    return Call("DELETE", f"{API_PREFIX}/scene-graphs/{_segment(graph_id)}", _nothing)


def list_graphs(limit: int | None, cursor: str | None) -> Call[SceneGraphPage]:
    params: dict[str, Any] = {}
    if limit is not None:
        params["limit"] = limit
    if cursor is not None:
        params["cursor"] = cursor
    return Call("GET", f"{API_PREFIX}/scene-graphs", model_parser(SceneGraphPage), params=params)


def import_graph(graph: SceneGraph | dict[str, Any]) -> Call[SceneGraphImported]:
    body = graph.model_dump(mode="json") if isinstance(graph, SceneGraph) else graph
    return Call(
        "POST", f"{API_PREFIX}/scene-graphs/import", model_parser(SceneGraphImported, (200, 201)), json=body
    )


def query(graph_id: str, request: QueryRequest | dict[str, Any] | str) -> Call[QueryResult]:
    body = _request_model(QueryRequest, request).model_dump(mode="json", exclude_none=True)
    return Call("POST", f"{API_PREFIX}/scene-graphs/{_segment(graph_id)}/query", model_parser(QueryResult), json=body)


def search(request: SearchRequest | dict[str, Any] | str) -> Call[SearchResult]:
    body = _request_model(SearchRequest, request).model_dump(mode="json", exclude_none=True)
    return Call("POST", f"{API_PREFIX}/search", model_parser(SearchResult), json=body)


# --------------------------------------------------------------------------- events


def to_job_event(message: SseMessage) -> JobEvent | None:
    """A typed event, or None for a message this client version does not know (skipped)."""
    try:
        event_type = JobEventType(message.event)
    except ValueError:
        return None
    try:
        data = orjson.loads(message.data) if message.data else {}
        seq = int(message.id) if message.id is not None else 0
    except (ValueError, orjson.JSONDecodeError) as exc:
        raise GraphWriterError(BAD_RESPONSE, f"unreadable {message.event!r} event") from exc
    if not isinstance(data, dict):
        raise GraphWriterError(BAD_RESPONSE, f"{message.event!r} event data is not an object")
    if isinstance(data.get("data"), dict) and data.get("type") == event_type.value:
        data = data["data"]  # tolerate a server that sends the whole JobEvent as data
    return JobEvent(seq=max(seq, 0), type=event_type, data=data)


class JobEventReader:
    """Bytes of an event stream in, typed job events out (keep-alives and unknown types dropped)."""

    def __init__(self) -> None:
        self._lines = SseLineSplitter()
        self._decoder = SseDecoder()

    def feed(self, chunk: bytes) -> list[JobEvent]:
        try:
            lines = self._lines.feed(chunk)
            messages = [m for m in (self._decoder.feed(line) for line in lines) if m is not None]
        except ValueError as exc:  # an event over the size limit
            raise GraphWriterError(BAD_RESPONSE, str(exc)) from exc
        return [e for e in (to_job_event(m) for m in messages) if e is not None]

    def close(self) -> list[JobEvent]:
        """Events completed by the end of the stream (a final line without its newline)."""
        events = []
        for line in [*self._lines.flush(), ""]:
            message = self._decoder.feed(line)
            event = to_job_event(message) if message else None
            if event is not None:
                events.append(event)
        return events
