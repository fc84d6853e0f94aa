"""``/v1/scene-graphs``: upload scans for inference, and store, list, fetch, export, delete graphs."""

from __future__ import annotations

import hashlib
import re
import uuid

import orjson
from fastapi import APIRouter, Depends, Header, Path, Query, Request, Response
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from graphwrit3r.model.io.types import ScanFormatError
from graphwrit3r.schemas.api import ErrorInfo, JobAccepted, JobStatus, SceneGraphImported, SceneGraphPage
from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.options import GenerateOptions

from ..auth import require_api_key
from ..errors import SCAN_ERROR_STATUS, ApiError, error_response, error_responses, scan_error_to_api
from ..exports import EXPORT_MEDIA_TYPES, ExportFormat, ThreeDssgPart, export_media_type, render_graph
from ..jobs import JobService
from ..negotiation import accept_json, conditional_response, require_acceptable
from ..responses import FastJSONResponse
from ..state import ServerState, get_jobs, get_state, get_storage
from ..storage.base import Storage, UploadedFile, utc_now
from ..uploads import receive_upload

router = APIRouter(prefix="/v1/scene-graphs", tags=["scene graphs"], dependencies=[Depends(require_api_key)])

MAX_CURSOR = 2**63 - 1  # SQLite's INTEGER range
IDEMPOTENCY_KEY = re.compile(r"^[\x21-\x7e]{1,255}$")  # visible ASCII, as the IETF draft's examples
GraphId = Path(min_length=1, max_length=128, description="A stored scene graph's id.")

UPLOAD_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "properties": {
                        "point_cloud": {"type": "string", "format": "binary",
                                        "description": "A point cloud in any format the readers accept."},
                        "gaussians": {"type": "string", "format": "binary",
                                      "description": "Gaussian splats (.ply, .compressed.ply, .splat, .spz, ...)."},
                        "options": {"$ref": "#/components/schemas/GenerateOptions",
                                    "description": "GenerateOptions, sent as a JSON part.",
                                    "example": {"max_objects": 50, "seed": 0}},
                    },
                },
                "encoding": {"options": {"contentType": "application/json"}},
            }
        },
    }
}

IMPORT_EXAMPLE = {
    "objects": [
        {"id": 0, "label": "floor", "center": [2.0, 1.5, 0.0], "size": [4.0, 3.0, 0.05], "yaw": 0.0},
        {"id": 1, "label": "chair", "center": [1.2, 0.8, 0.45], "size": [0.5, 0.5, 0.9], "yaw": 1.57},
    ],
    "relationships": [{"subject": 1, "predicate": "standing on", "object": 0}],
}

# final job error code -> HTTP status of a ?wait=true answer
WAIT_ERROR_STATUS: dict[str, int] = {**SCAN_ERROR_STATUS, "inference_timeout": 504, "cancelled": 409, "inference_failed": 500,
                                     "interrupted": 503, "upload_missing": 503, "replica_lost": 503}


def _parse_options(raw: bytes | None) -> GenerateOptions:
    if raw is None or not raw.strip():
        return GenerateOptions()
    try:
        return GenerateOptions.model_validate_json(raw)
    except ValidationError as exc:
        problems = [{"loc": [str(p) for p in e["loc"]], "msg": e["msg"]} for e in exc.errors()[:50]]
        raise ApiError(422, "invalid_options", "options failed validation", {"errors": problems}) from None


def _discard(jobs: JobService, files: list[UploadedFile]) -> None:
    for upload in files:
        jobs.uploads.delete(upload.path)


@router.post(
    "",
    status_code=202,
    dependencies=[Depends(accept_json)],
    summary="Upload a scan and infer its scene graph",
    description="Multipart upload with `point_cloud` and/or `gaussians` files and an optional JSON `options` "
    "part (`GenerateOptions`). Answers 202 with the job's URLs; with `?wait=true`, 200 with the graph "
    "if it finishes within the request timeout, else 202 with `Location` of the still-running job. "
    "An `Idempotency-Key` header makes retries safe: the same key with the same files and options "
    "answers with the job the first request created (header `Idempotent-Replayed: true`), never a "
    "second job, even across restarts; the same key with a different request is 422 "
    "`idempotency_key_reused`.",
    openapi_extra=UPLOAD_BODY,
    responses={
        200: {"model": SceneGraph, "description": "the finished graph (`?wait=true`)"},
        202: {"model": JobAccepted, "description": "queued (or, with `?wait=true`, still running at the timeout)"},
        **error_responses(401, 406, 408, 409, 413, 415, 422, 500, 503, 504),
    },
)
async def create_scene_graph(
    request: Request,
    wait: bool = Query(False, description="Wait for the graph instead of answering 202 at once."),
    timeout: float | None = Query(None, gt=0, le=86400, description="Seconds to wait (capped by the server)."),
    idempotency_key: str | None = Header(None, max_length=255, description="Makes a retried upload safe."),
    jobs: JobService = Depends(get_jobs),
) -> Response:
    state: ServerState = get_state(request)
    settings = state.settings
    if idempotency_key is not None and not IDEMPOTENCY_KEY.match(idempotency_key):
        raise ApiError(422, "invalid_idempotency_key", "Idempotency-Key must be 1-255 visible ASCII characters")
    job_id = uuid.uuid4().hex
    jobs.check_accepting()  # a draining or full server says so before taking the body
    upload = await receive_upload(
        request, jobs.uploads, job_id, settings.max_upload_bytes, settings.max_options_bytes,
        settings.body_timeout_s,
    )
    replayed = False
    try:
        if not upload.files:
            raise ApiError(422, "no_scan", "send a `point_cloud` and/or a `gaussians` file")
        options = _parse_options(upload.options)
        fingerprint = _fingerprint(upload.digest, options)
        hit = jobs.storage.find_idempotency_key(idempotency_key) if idempotency_key is not None else None
        if hit is not None:
            job, replayed = jobs.replay(idempotency_key or "", hit, fingerprint), True
        else:
            jobs.check_accepting()
            # imported here: the tiling writer brings torch and transformers, which a server app
            # serving another model (or none yet) must not pay for at import
            from graphwrit3r.model.tiling.writer import check_floor_area

            try:
                prepared = await run_in_threadpool(jobs.read, upload.files)
                check_floor_area(prepared.point_cloud, prepared.gaussians, options, settings.tiling_limits())
            except ScanFormatError as exc:
                raise scan_error_to_api(exc) from None
            job, created = jobs.submit_once(job_id, upload.files, options, prepared, idempotency_key, fingerprint)
            replayed = not created  # a concurrent request with the same key got there first
        if replayed:
            _discard(jobs, upload.files)
    except BaseException:
        _discard(jobs, upload.files)
        raise
    job_id = job.id
    status_url, events_url = f"/v1/jobs/{job_id}", f"/v1/jobs/{job_id}/events"
    extra = {"Idempotent-Replayed": "true"} if replayed else {}
    if wait:
        limit = min(timeout or settings.wait_timeout_s, settings.wait_timeout_s)
        answer = await _wait_for_graph(state, jobs, job_id, status_url, limit)
        answer.headers.update(extra)
        return answer
    accepted = JobAccepted(job_id=job_id, status=job.status, status_url=status_url, events_url=events_url)
    return FastJSONResponse(accepted.model_dump(mode="json"), status_code=202,
                            headers={"Location": status_url, **extra})


def _fingerprint(parts_digest: str, options: GenerateOptions) -> str:
    """The request an Idempotency-Key stands for: the files, and the options as parsed (not as spelled)."""
    canonical = options.model_dump_json(exclude_unset=True)
    return hashlib.sha256(f"{parts_digest}\0{canonical}".encode()).hexdigest()


async def _wait_for_graph(state: ServerState, jobs: JobService, job_id: str, status_url: str, timeout: float
                          ) -> Response:
    finished = await jobs.events.wait_closed(job_id, timeout)
    job = jobs.get(job_id)
    if not finished or job is None or not job.status.is_final:
        # 202, not 504: the job is alive and has a URL, so a client polls it instead of uploading again
        accepted = JobAccepted(job_id=job_id, status=job.status if job else JobStatus.QUEUED, status_url=status_url,
                               events_url=f"{status_url}/events")
        return FastJSONResponse(accepted.model_dump(mode="json"), status_code=202,
                                headers={"Location": status_url, "Retry-After": str(state.settings.retry_after_s)})
    if job.status is JobStatus.SUCCEEDED and job.graph_id and state.storage is not None:
        graph = state.storage.get_graph(job.graph_id)
        if graph is not None:
            return FastJSONResponse(graph.model_dump(mode="json"), status_code=200, headers={"Location": status_url})
    error = job.error or ErrorInfo(code="graph_missing", message="the job finished without a stored graph")
    error = error.model_copy(update={"details": {**error.details, "job_id": job_id}})
    return error_response(WAIT_ERROR_STATUS.get(error.code, 422), error, {"Location": status_url})


@router.get("", response_model=SceneGraphPage, summary="List stored scene graphs, newest first",
            responses=error_responses(401, 406, 422), dependencies=[Depends(accept_json)])
def list_scene_graphs(
    request: Request,
    limit: int = Query(20, ge=1, le=1000, description="Page size (capped by the server's max_page_size)."),
    cursor: str | None = Query(None, max_length=20, description="`next_cursor` from the previous page."),
    storage: Storage = Depends(get_storage),
) -> SceneGraphPage:
    if cursor is not None and not (cursor.isdigit() and cursor.isascii()):
        raise ApiError(422, "invalid_cursor", "cursor must be a `next_cursor` from a previous page")
    if cursor is not None and int(cursor) > MAX_CURSOR:
        raise ApiError(422, "invalid_cursor", f"cursor must be at most {MAX_CURSOR}", {"max": MAX_CURSOR})
    limit = min(limit, get_state(request).settings.max_page_size)
    items, next_cursor = storage.list_graphs(limit, int(cursor) if cursor is not None else None)
    return SceneGraphPage(items=items, next_cursor=None if next_cursor is None else str(next_cursor),
                          total=storage.count_graphs())


@router.post(
    "/import",
    status_code=201,
    dependencies=[Depends(accept_json)],
    response_model=SceneGraphImported,
    summary="Store a scene graph made elsewhere",
    description="The graph is validated against the schema and stored under a new id, so it can be "
    "queried and exported like any other.",
    responses=error_responses(401, 406, 409, 413, 422),
    openapi_extra={"requestBody": {"content": {"application/json": {"example": IMPORT_EXAMPLE}}}},
)
def import_scene_graph(graph: SceneGraph, response: Response, storage: Storage = Depends(get_storage)
                       ) -> SceneGraphImported:
    stored = graph.model_copy(update={"id": uuid.uuid4().hex, "created_at": utc_now()})
    try:  # the schema admits values JSON cannot carry back out (ids beyond 64 bits, lone surrogates)
        orjson.dumps(stored.model_dump(mode="json"))
    except (orjson.JSONEncodeError, UnicodeError) as exc:
        raise ApiError(422, "invalid_graph", f"graph cannot be stored as JSON: {exc}") from None
    storage.put_graph(stored, "import")
    response.headers["Location"] = f"/v1/scene-graphs/{stored.id}"
    return SceneGraphImported(id=stored.id, graph=stored)


@router.get(
    "/{graph_id}",
    summary="Fetch a scene graph (optionally exported)",
    description="`format=json` (default) is the stored graph; `3dssg` is a zip of the benchmark's "
    "`objects.json` and `relationships.json` (or one of them with `part=`); `spark-dsg` is a file "
    "`spark_dsg.DynamicSceneGraph.load` reads (501 when this build lacks `spark_dsg`); `graphml`; `glb`. "
    "Answers carry an `ETag`; send it back in `If-None-Match` to get 304 while the graph is unchanged.",
    response_class=Response,
    responses={
        200: {
            "description": "The graph (`format=json`) or its export.",
            "content": {
                "application/json": {"schema": {"anyOf": [{"$ref": "#/components/schemas/SceneGraph"},
                                                          {"type": "object"}]}},
                **{media: {"schema": {"type": "string", "format": "binary"}} for media in EXPORT_MEDIA_TYPES},
            },
        },
        304: {"description": "not modified (`If-None-Match` matched the current `ETag`)"},
        **error_responses(401, 404, 406, 422, 501),
    },
)
def get_scene_graph(
    request: Request,
    graph_id: str = GraphId,
    format: ExportFormat = Query(ExportFormat.JSON, description="json, or an export format."),
    part: ThreeDssgPart | None = Query(None, description="format=3dssg only: one of its two files."),
    storage: Storage = Depends(get_storage),
) -> Response:
    graph = storage.get_graph(graph_id)
    if graph is None:
        raise ApiError(404, "graph_not_found", f"no scene graph {graph_id!r}", {"graph_id": graph_id})
    require_acceptable(request, export_media_type(format, part))
    rendered = render_graph(graph, format, part)
    headers = {"Content-Disposition": f'attachment; filename="{rendered.filename}"'} if rendered.filename else {}
    return conditional_response(request, rendered.body, rendered.media_type, headers)


@router.delete("/{graph_id}", status_code=204, summary="Delete a scene graph", response_class=Response,
               responses=error_responses(401, 404))
def delete_scene_graph(request: Request, graph_id: str = GraphId, storage: Storage = Depends(get_storage)
                       ) -> Response:
    if not storage.delete_graph(graph_id):
        raise ApiError(404, "graph_not_found", f"no scene graph {graph_id!r}", {"graph_id": graph_id})
    state = get_state(request)
    if state.jobs is not None:
        state.jobs.previews.delete(graph_id)
    engine = state.query_engine
    if engine is not None:
        engine.forget(graph_id)
    return Response(status_code=204)
