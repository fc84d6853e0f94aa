"""HTTP conventions on a real uvicorn: Accept (406), ETag / If-None-Match (304), gzip, HEAD, exports."""

from __future__ import annotations

import gzip
import io
import json
import sys
import zipfile

import pytest

from graphwrit3r.server.negotiation import accepts, not_modified

GRAPH = {
    "objects": [{"id": i, "label": "chair" if i else "floor", "center": [i * 0.1, 1.0, 0.4], "size": [0.5, 0.5, 0.9],
                 "yaw": 0.0, "confidence": 0.5} for i in range(40)],
    "relationships": [{"subject": i, "predicate": "standing on", "object": 0, "confidence": 0.75} for i in range(1, 40)],
}


@pytest.fixture()
def served(api, tmp_path):
    with api.threaded_app(tmp_path, api.ControlledModel(), gzip_min_bytes=2000) as srv, srv.client() as client:
        graph_id = client.post("/v1/scene-graphs/import", json=GRAPH).json()["id"]
        yield client, graph_id


def test_accept_header_parsing():
    assert accepts(None, "application/json") and accepts("", "application/json")
    assert accepts("application/*;q=0.5", "application/json")
    assert not accepts("text/html", "application/json")
    assert not accepts("*/*, application/zip;q=0", "application/zip")
    assert accepts("*/*, application/zip;q=0", "model/gltf-binary")
    assert not_modified('W/"abc", "def"', 'W/"def"') and not_modified("*", 'W/"x"')
    assert not not_modified('"abc"', 'W/"abd"') and not not_modified(None, 'W/"x"')


def test_unacceptable_accept_is_406_before_any_work(served, api, scans):
    client, graph_id = served
    error = api.assert_error(client.get(f"/v1/scene-graphs/{graph_id}", headers={"Accept": "text/html"}),
                             406, "not_acceptable")
    assert error["details"]["available"] == ["application/json"]
    api.assert_error(client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "glb"},
                                headers={"Accept": "application/json"}), 406, "not_acceptable")
    assert client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "glb"},
                      headers={"Accept": "model/*"}).status_code == 200
    api.assert_error(client.get("/v1/scene-graphs", headers={"Accept": "text/csv"}), 406, "not_acceptable")
    before = client.get("/v1/scene-graphs").json()["total"]
    refused = api.upload(client, {"point_cloud": scans["ply_binary"][1]}, headers={"Accept": "image/png"})
    api.assert_error(refused, 406, "not_acceptable")
    assert client.get("/v1/scene-graphs").json()["total"] == before


def test_etag_gives_304_for_graphs_and_exports(served):
    client, graph_id = served
    for params in ({}, {"format": "glb"}, {"format": "3dssg"}, {"format": "graphml"}):
        first = client.get(f"/v1/scene-graphs/{graph_id}", params=params)
        etag = first.headers["etag"]
        assert first.status_code == 200 and etag.startswith('W/"')
        again = client.get(f"/v1/scene-graphs/{graph_id}", params=params, headers={"If-None-Match": etag})
        assert again.status_code == 304 and again.content == b"" and again.headers["etag"] == etag
        stale = client.get(f"/v1/scene-graphs/{graph_id}", params=params, headers={"If-None-Match": 'W/"old"'})
        assert stale.status_code == 200 and stale.content == first.content
    json_tag = client.get(f"/v1/scene-graphs/{graph_id}").headers["etag"]
    assert json_tag != client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "glb"}).headers["etag"]


def test_large_json_is_gzipped_and_small_is_not(served):
    client, graph_id = served
    raw = client.get(f"/v1/scene-graphs/{graph_id}", headers={"Accept-Encoding": "gzip"})
    assert raw.headers["content-encoding"] == "gzip" and "accept-encoding" in raw.headers["vary"].lower()
    assert json.loads(raw.content)["objects"][39]["label"] == "chair"  # httpx decodes it
    assert int(raw.headers["content-length"]) < len(raw.content) / 3
    plain = client.get(f"/v1/scene-graphs/{graph_id}", headers={"Accept-Encoding": "identity"})
    assert "content-encoding" not in plain.headers and plain.content == raw.content
    small = client.get("/healthz", headers={"Accept-Encoding": "gzip"})
    assert "content-encoding" not in small.headers
    with client.stream("GET", f"/v1/scene-graphs/{graph_id}", headers={"Accept-Encoding": "gzip"}) as stream:
        assert gzip.decompress(b"".join(stream.iter_raw())) == raw.content


def test_head_answers_like_get_without_a_body(served, api):
    client, graph_id = served
    for path, params in ((f"/v1/scene-graphs/{graph_id}", {"format": "glb"}), ("/healthz", {}), ("/metrics", {}),
                         ("/v1/scene-graphs", {}), ("/docs", {})):
        get, head = client.get(path, params=params), client.head(path, params=params)
        assert head.status_code == get.status_code == 200 and head.content == b""
        assert head.headers["content-type"] == get.headers["content-type"]
        if path != "/metrics":  # the scrape itself moves the counters
            assert head.headers.get("content-length") == get.headers.get("content-length")
    assert client.head("/v1/scene-graphs/nope").status_code == 404
    assert client.head("/v1/search").status_code == 405  # POST only: no GET to mirror


def test_head_on_a_live_event_stream_returns_at_once(api, scans, tmp_path):
    model = api.ControlledModel(blocking=True)
    with api.threaded_app(tmp_path, model) as srv, srv.client() as client:
        job_id = api.upload(client, {"point_cloud": scans["ply_binary"][1]}).json()["job_id"]
        assert model.started.wait(10)
        head = client.head(f"/v1/jobs/{job_id}/events")
        assert head.status_code == 200 and head.headers["content-type"].startswith("text/event-stream")
        assert head.content == b"" and client.get(f"/v1/jobs/{job_id}").json()["status"] == "running"
        model.release.set()
        assert api.wait_for_job(client, job_id)["status"] == "succeeded"


def test_3dssg_export_is_the_two_benchmark_files(served, api):
    client, graph_id = served
    archive = client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "3dssg"})
    assert archive.headers["content-type"] == "application/zip"
    assert archive.headers["content-disposition"] == f'attachment; filename="{graph_id}.3dssg.zip"'
    with zipfile.ZipFile(io.BytesIO(archive.content)) as files:
        assert sorted(files.namelist()) == ["objects.json", "relationships.json"]
        objects = json.loads(files.read("objects.json"))
        relationships = json.loads(files.read("relationships.json"))
    assert objects["scans"][0]["objects"][1]["label"] == "chair"
    assert len(relationships["scans"][0]["relationships"]) == 39
    part = client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "3dssg", "part": "relationships"})
    assert part.headers["content-type"] == "application/json" and part.json() == relationships
    api.assert_error(client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "glb", "part": "objects"}),
                     422, "invalid_part")


def test_spark_dsg_without_the_package_is_501(served, api, monkeypatch):
    client, graph_id = served
    monkeypatch.setitem(sys.modules, "spark_dsg", None)  # what `import spark_dsg` sees when it is not installed
    error = api.assert_error(client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "spark-dsg"}),
                             501, "format_unavailable")
    assert "graphwrit3r[spark]" in error["message"]


def test_spark_dsg_export_over_http_loads_in_spark_dsg(served, tmp_path):
    spark_dsg = pytest.importorskip("spark_dsg")
    client, graph_id = served
    response = client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "spark-dsg"})
    assert response.status_code == 200 and response.headers["content-type"] == "application/json"
    path = tmp_path / f"{graph_id}.sparkdsg.json"
    path.write_bytes(response.content)
    loaded = spark_dsg.DynamicSceneGraph.load(str(path))
    assert loaded.num_nodes() == 40 and loaded.num_edges() == 39
