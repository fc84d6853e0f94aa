"""The OpenAPI document of a running server tells the truth, and /docs and /redoc work with no network."""

from __future__ import annotations

import re

import httpx
import pytest

from graphwrit3r.clients.local_server import ThreadedServer
from graphwrit3r.schemas import api as api_models
from graphwrit3r.schemas import graph as graph_models
from graphwrit3r.server.app import create_app
from graphwrit3r.server.settings import ServerSettings

OPERATION_IDS = {
    ("get", "/healthz"): "healthz", ("get", "/readyz"): "readyz", ("get", "/metrics"): "metrics",
    ("post", "/v1/scene-graphs"): "createSceneGraph", ("get", "/v1/scene-graphs"): "listSceneGraphs",
    ("post", "/v1/scene-graphs/import"): "importSceneGraph", ("get", "/v1/scene-graphs/{graph_id}"): "getSceneGraph",
    ("delete", "/v1/scene-graphs/{graph_id}"): "deleteSceneGraph",
    ("get", "/v1/scene-graphs/{graph_id}/preview"): "getPreview", ("get", "/v1/jobs/{job_id}"): "getJob",
    ("delete", "/v1/jobs/{job_id}"): "cancelJob", ("get", "/v1/jobs/{job_id}/events"): "jobEvents",
    ("post", "/v1/scene-graphs/{graph_id}/query"): "queryGraph", ("post", "/v1/search"): "searchGraphs",
}


def _no_model(_settings):
    raise RuntimeError("no model in this test: only the documents are served")


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    app = create_app(ServerSettings(data_dir=tmp_path_factory.mktemp("openapi")), model_loader=_no_model)
    with ThreadedServer(app, ready_path="/healthz") as srv:
        yield srv


@pytest.fixture(scope="module")
def spec(served) -> dict:
    return httpx.get(f"{served.url}/openapi.json", timeout=60).json()


def _operations(spec: dict):
    for path, item in spec["paths"].items():
        for method, operation in item.items():
            yield method, path, operation


def test_operation_ids_are_stable_camel_case(spec):
    found = {(method, path): op["operationId"] for method, path, op in _operations(spec)}
    assert found == OPERATION_IDS
    assert all(re.fullmatch(r"[a-z]+(?:[A-Z][a-z0-9]*)*", op_id) for op_id in found.values())


def test_every_error_response_is_our_error_model_with_an_example(spec):
    assert "HTTPValidationError" not in str(spec) and "ValidationError" not in spec["components"]["schemas"]
    for method, path, operation in _operations(spec):
        errors = {s: r for s, r in operation["responses"].items() if s[0] in "45" and (path, s) != ("/readyz", "503")}
        if path not in ("/healthz", "/readyz", "/metrics"):
            assert "401" in errors and "422" in errors, (method, path)
        for status, response in errors.items():
            content = response["content"]["application/json"]
            assert content["schema"] == {"$ref": "#/components/schemas/ErrorResponse"}, (method, path, status)
            example = api_models.ErrorBody.model_validate(content["example"])
            assert re.fullmatch(r"[a-z0-9_]+", example.error.code)
    schema = spec["components"]["schemas"]["ErrorResponse"]
    assert schema["properties"]["error"] == {"$ref": "#/components/schemas/ErrorInfo"}


def test_success_examples_are_valid_bodies(spec):
    models = {**{n: getattr(api_models, n) for n in dir(api_models)}, **{n: getattr(graph_models, n)
                                                                          for n in dir(graph_models)}}
    checked = set()
    for _method, _path, operation in _operations(spec):
        for status, response in operation["responses"].items():
            body = response.get("content", {}).get("application/json", {})
            if (status[0] != "2" and operation["operationId"] != "readyz") or "example" not in body:
                continue
            ref = body["schema"].get("$ref") or body["schema"].get("anyOf", [{}])[0].get("$ref")
            models[ref.rsplit("/", 1)[1]].model_validate(body["example"])
            checked.add((operation["operationId"], status))
    main = {("createSceneGraph", "202"), ("createSceneGraph", "200"), ("getSceneGraph", "200"), ("getJob", "200"),
            ("listSceneGraphs", "200"), ("importSceneGraph", "201"), ("cancelJob", "200"), ("readyz", "503")}
    assert main <= checked


def test_docs_pages_load_their_assets_from_this_server(served):
    with httpx.Client(base_url=served.url, timeout=60) as client:
        for page, assets in (("/docs", ("swagger-ui-bundle.js", "swagger-ui.css")), ("/redoc", ("redoc.standalone.js",))):
            html = client.get(page)
            assert html.status_code == 200 and html.headers["content-type"].startswith("text/html")
            urls = re.findall(r'(?:src|href)="([^"]+)"', html.text)
            assert urls and all(u.startswith("/") for u in urls), urls  # nothing from a CDN
            assert "fonts.googleapis" not in html.text and "cdn.jsdelivr" not in html.text
            for name in assets:
                url = next(u for u in urls if u.endswith(name))
                asset = client.get(url)
                assert asset.status_code == 200 and len(asset.content) > 100_000, url
                if "swagger-ui-bundle" in name:
                    assert "SwaggerUIBundle" in asset.text
        assert client.get("/docs/oauth2-redirect").status_code == 200
