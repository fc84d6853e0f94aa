"""The OpenAPI document made to match what the server really answers.

* operationIds are the route functions' names in camelCase (``createSceneGraph``, ``getJob``), so
  generated clients get stable, readable method names.
* Every error response is :class:`~.errors.ErrorResponse` (``/readyz``'s 503 is its
  ``Readiness`` body, as documented there): FastAPI documents its own 422 body
  (``HTTPValidationError``) wherever a route has parameters, but our handlers answer with ours.
* Every error response and the main success responses carry a realistic example.
* The upload's ``options`` part is described by the real ``GenerateOptions`` schema (sent as a
  JSON part), not as a string, so generated clients and property-based tests send real options.
"""

from __future__ import annotations

import re
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from fastapi.routing import APIRoute

ERROR_SCHEMA = "ErrorResponse"
_FASTAPI_VALIDATION = ("HTTPValidationError", "ValidationError")

# status -> an error this server really answers with at that status
ERROR_EXAMPLES: dict[int, tuple[str, str, dict[str, Any]]] = {
    401: ("unauthorized", "missing or invalid API key", {}),
    404: ("graph_not_found", "no scene graph '9b2f0c'", {"graph_id": "9b2f0c"}),
    406: ("not_acceptable", "this resource is only available as application/json",
          {"available": ["application/json"], "accept": "text/html"}),
    409: ("idempotency_key_reused", "Idempotency-Key 'upload-42' was used with a different request",
          {"idempotency_key": "upload-42", "job_id": "4c1d7e"}),
    413: ("file_too_large", "upload exceeds the 512 MiB limit", {"limit": 536870912}),
    415: ("unknown_format", "point_cloud: not a format the readers know", {"field": "point_cloud"}),
    422: ("invalid_request", "request failed validation",
          {"errors": [{"loc": ["query", "limit"], "msg": "Input should be greater than or equal to 1"}]}),
    429: ("too_many_requests", "too many requests", {}),
    500: ("internal_error", "internal server error", {}),
    501: ("format_unavailable", "export format 'spark-dsg' is not available in this build: "
          "the Spark-DSG export needs the spark_dsg package: pip install 'graphwrit3r[spark]'", {"format": "spark-dsg"}),
    503: ("queue_full", "16 jobs are queued; retry later", {"max_queue": 16}),
    504: ("inference_timeout", "inference took longer than 600 s", {"job_id": "4c1d7e"}),
}

_GRAPH = {
    "id": "9b2f0c", "created_at": "2026-03-01T12:00:00Z", "model": {"name": "graphwrit3r", "version": "15"},
    "frame": {"units": "m", "up": "+z"},
    "inputs": [{"modality": "point_cloud", "format": "ply", "count": 812345, "kept": 800001,
                "dropped": {"non_finite": 12344}}],
    "objects": [
        {"id": 0, "label": "floor", "center": [2.0, 1.5, 0.0], "size": [4.0, 3.0, 0.05], "yaw": 0.0, "confidence": 0.97},
        {"id": 1, "label": "chair", "center": [1.2, 0.8, 0.45], "size": [0.5, 0.5, 0.9], "yaw": 1.57,
         "confidence": 0.81},
    ],
    "relationships": [{"subject": 1, "predicate": "standing on", "object": 0, "confidence": 0.9}],
    "timings_ms": {"read": 210.0, "encode": 95.0, "decode": 4100.0},
}
_JOB = {"id": "4c1d7e", "status": "succeeded", "stage": "decode", "progress": {"tokens": 612}, "error": None,
        "graph_id": "9b2f0c", "created_at": "2026-03-01T11:59:55Z", "started_at": "2026-03-01T11:59:55Z",
        "finished_at": "2026-03-01T12:00:00Z", "attempts": 1}

# operationId -> status -> example body
SUCCESS_EXAMPLES: dict[str, dict[str, Any]] = {
    "healthz": {"200": {"status": "ok"}},
    "readyz": {"200": {"ready": True, "model": {"name": "graphwrit3r", "version": "15"}, "queue_depth": 0,
                       "detail": None},
               "503": {"ready": False, "model": None, "queue_depth": 0, "detail": "loading and warming up the model"}},
    "createSceneGraph": {"202": {"job_id": "4c1d7e", "status": "queued", "status_url": "/v1/jobs/4c1d7e",
                                 "events_url": "/v1/jobs/4c1d7e/events"},
                         "200": _GRAPH},
    "listSceneGraphs": {"200": {"items": [{"id": "9b2f0c", "created_at": "2026-03-01T12:00:00Z",
                                           "model": {"name": "graphwrit3r", "version": "15"}, "object_count": 2,
                                           "relationship_count": 1, "source": "inference"}],
                                "next_cursor": None, "total": 1}},
    "importSceneGraph": {"201": {"id": "9b2f0c", "graph": _GRAPH}},
    "getSceneGraph": {"200": _GRAPH},
    "getJob": {"200": _JOB},
    "cancelJob": {"200": {**_JOB, "status": "cancelled", "graph_id": None,
                          "error": {"code": "cancelled", "message": "cancelled by the client", "details": {}}}},
}


def operation_id(route: APIRoute) -> str:
    """``create_scene_graph`` -> ``createSceneGraph``."""
    head, *rest = route.name.split("_")
    return head + "".join(word.capitalize() for word in rest)


def error_example(status: int) -> dict[str, Any]:
    code, message, details = ERROR_EXAMPLES.get(status, ("http_error", "error", {}))
    return {"error": {"code": code, "message": message, "details": details}}


def _fix_operation(operation: dict[str, Any]) -> None:
    examples = SUCCESS_EXAMPLES.get(operation.get("operationId", ""), {})
    for status, response in operation.get("responses", {}).items():
        json_body = response.get("content", {}).get("application/json")
        ref = (json_body or {}).get("schema", {}).get("$ref", "")
        if status[0] in "45" and (json_body is None or ref.rsplit("/", 1)[-1] in (ERROR_SCHEMA, *_FASTAPI_VALIDATION)):
            response["content"] = {"application/json": {
                "schema": {"$ref": f"#/components/schemas/{ERROR_SCHEMA}"}, "example": error_example(int(status))}}
            response["description"] = response.get("description") or "error"
        elif json_body is not None and status in examples:
            json_body["example"] = examples[status]


def _drop_unused_validation_schemas(spec: dict[str, Any]) -> None:
    text = str(spec["paths"])
    schemas = spec.get("components", {}).get("schemas", {})
    for name in _FASTAPI_VALIDATION:
        if f"#/components/schemas/{name}" not in text:
            schemas.pop(name, None)


def _add_options_schema(spec: dict[str, Any]) -> None:
    """``GenerateOptions`` and the models it uses, as components (no route takes it as a body)."""
    from graphwrit3r.schemas.options import GenerateOptions

    schema = GenerateOptions.model_json_schema(ref_template="#/components/schemas/{model}")
    schemas = spec.setdefault("components", {}).setdefault("schemas", {})
    for name, definition in schema.pop("$defs", {}).items():
        schemas.setdefault(name, definition)
    schemas["GenerateOptions"] = schema


def truthful_openapi(app: FastAPI) -> dict[str, Any]:
    """Build (once) and cache the document; install with ``app.openapi = lambda: truthful_openapi(app)``."""
    if app.openapi_schema is not None:
        return app.openapi_schema
    spec = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
    for path_item in spec.get("paths", {}).values():
        for method, operation in path_item.items():
            if re.fullmatch(r"get|put|post|delete|patch|head|options", method):
                _fix_operation(operation)
    _drop_unused_validation_schemas(spec)
    _add_options_schema(spec)
    app.openapi_schema = spec
    return spec
