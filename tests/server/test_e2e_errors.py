"""Each error the API promises, in the one error shape, from a real uvicorn process."""

from __future__ import annotations

import io
import zipfile

import orjson
import pytest


def test_upload_over_limit_by_content_length_is_413(server, api):
    big = b"\0" * (5 << 20)
    with server.client() as client:
        response = client.post("/v1/scene-graphs", files={"point_cloud": ("big.ply", big)})
    error = api.assert_error(response, 413, "file_too_large")
    assert error["details"]["limit_bytes"] == 4 << 20


def test_upload_over_limit_while_streaming_is_413(server, api):
    """No Content-Length (chunked): the limit is enforced as bytes arrive, not after the body is read."""
    boundary = "gwboundary"
    head = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"point_cloud\"; filename=\"big.ply\"\r\n"
            "Content-Type: application/octet-stream\r\n\r\n").encode()

    def body():
        yield head
        for _ in range(6):
            yield b"\0" * (1 << 20)
        yield f"\r\n--{boundary}--\r\n".encode()

    with server.client() as client:
        response = client.post("/v1/scene-graphs", content=body(),
                               headers={"Content-Type": f"multipart/form-data; boundary={boundary}"})
    api.assert_error(response, 413, "file_too_large")
    assert not list((server.serve_dir / "uploads").glob("*big*")), "partial upload left on disk"


def test_unknown_format_is_415(server, api, tmp_path):
    junk = tmp_path / "notes.txt"
    junk.write_bytes(b"this is not a scan at all\n" * 10)
    with server.client() as client:
        api.assert_error(api.upload(client, {"point_cloud": junk}), 415, "unknown_format")


def test_non_multipart_body_is_415(server, api):
    with server.client() as client:
        response = client.post("/v1/scene-graphs", json={"point_cloud": "x"})
    api.assert_error(response, 415, "unsupported_media_type")


def test_truncated_ply_is_422_with_reader_code(server, api, scans, tmp_path):
    data = scans["ply_binary"][1].read_bytes()
    broken = tmp_path / "broken.ply"
    broken.write_bytes(data[: len(data) // 2])
    with server.client() as client:
        api.assert_error(api.upload(client, {"point_cloud": broken}), 422, "ply_truncated")


def test_point_cloud_as_gaussians_is_422_wrong_modality(server, api, scans):
    with server.client() as client:
        api.assert_error(api.upload(client, {"gaussians": scans["ply_binary"][1]}), 422, "wrong_modality")


@pytest.mark.parametrize("options", ['{"max_objects": -1}', '{"temperature": "hot"}', "{not json", '{"bogus": 1}',
                                     '{"min_evidence": 1.5}', '{"grounding": "maybe"}', '{"min_consistency": -0.1}'])
def test_bad_options_are_422(server, api, scans, options):
    with server.client() as client:
        response = api.upload(client, {"point_cloud": scans["ply_binary"][1]}, options=options)
    assert api.assert_error(response, 422, "invalid_options")["details"]["errors"]


def test_upload_without_scan_is_422(server, api):
    with server.client() as client:
        response = client.post("/v1/scene-graphs", files={"options": (None, "{}", "application/json")})
    api.assert_error(response, 422, "no_scan")


def test_unknown_form_field_is_422(server, api, scans):
    with server.client() as client:
        response = client.post("/v1/scene-graphs", files={"mesh": ("a.ply", b"ply\n")})
    api.assert_error(response, 422, "unknown_field")


def test_wait_timeout_is_202_with_the_job_location_and_job_keeps_running(server, api, scans):
    with server.client() as client:
        response = client.post(
            "/v1/scene-graphs", params={"wait": "true", "timeout": "0.001"},
            files={"point_cloud": ("room.ply", scans["ply_binary"][1].read_bytes()),
                   "options": (None, api.fast_options, "application/json")},
        )
        assert response.status_code == 202, response.text
        accepted = response.json()
        assert response.headers["location"] == accepted["status_url"] == f"/v1/jobs/{accepted['job_id']}"
        job = api.wait_for_job(client, accepted["job_id"])
        assert job["status"] == "succeeded"


@pytest.mark.parametrize("path", ["/v1/jobs/nope", "/v1/jobs/nope/events", "/v1/scene-graphs/nope", "/v1/nothing"])
def test_missing_things_are_404(server, api, path):
    with server.client() as client:
        api.assert_error(client.get(path), 404)


def test_validation_errors_use_the_error_shape(server, api):
    with server.client() as client:
        api.assert_error(client.get("/v1/scene-graphs", params={"limit": 0}), 422, "invalid_request")
        api.assert_error(client.get("/v1/scene-graphs", params={"cursor": "abc"}), 422, "invalid_cursor")
        api.assert_error(client.post("/v1/scene-graphs/import", content=b"[1,2"), 422, "invalid_request")
        api.assert_error(client.get("/v1/scene-graphs/x", params={"format": "obj"}), 422, "invalid_request")


def test_import_then_export_and_delete(server, api):
    graph = {"objects": [{"id": 0, "label": "floor", "center": [1, 1, 0], "size": [4, 4, 0.1], "yaw": 0},
                         {"id": 1, "label": "chair", "center": [1, 1, 0.5], "size": [0.5, 0.5, 1], "yaw": 0.3}],
             "relationships": [{"subject": 1, "predicate": "standing on", "object": 0}], "id": "mine"}
    with server.client() as client:
        response = client.post("/v1/scene-graphs/import", json=graph)
        assert response.status_code == 201, response.text
        graph_id = response.json()["id"]
        assert graph_id != "mine" and response.headers["location"] == f"/v1/scene-graphs/{graph_id}"
        stored = client.get(f"/v1/scene-graphs/{graph_id}").json()
        assert [o["label"] for o in stored["objects"]] == ["floor", "chair"]
        listing = client.get("/v1/scene-graphs", params={"limit": 1}).json()
        assert listing["items"][0]["id"] == graph_id and listing["items"][0]["source"] == "import"
        ssg = client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "3dssg"})
        assert ssg.status_code == 200
        assert sorted(zipfile.ZipFile(io.BytesIO(ssg.content)).namelist()) == ["objects.json", "relationships.json"]
        spark = client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "spark-dsg"})
        assert spark.status_code == 200 and isinstance(spark.json(), dict)
        graphml = client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "graphml"})
        assert graphml.headers["content-type"].startswith("application/graphml+xml") and b"chair" in graphml.content
        glb = client.get(f"/v1/scene-graphs/{graph_id}", params={"format": "glb"})
        assert glb.headers["content-type"] == "model/gltf-binary" and glb.content[:4] == b"glTF"
        query = client.post(f"/v1/scene-graphs/{graph_id}/query", json={"text": "chair"})
        assert query.status_code == 200, query.text
        assert query.json()["objects"][0]["object"]["label"] == "chair"
        search = client.post("/v1/search", json={"text": "chair", "graph_ids": [graph_id]})
        assert search.status_code == 200 and search.json()["graphs"][0]["graph_id"] == graph_id
        assert client.delete(f"/v1/scene-graphs/{graph_id}").status_code == 204
        api.assert_error(client.get(f"/v1/scene-graphs/{graph_id}"), 404, "graph_not_found")
        api.assert_error(client.delete(f"/v1/scene-graphs/{graph_id}"), 404, "graph_not_found")


def test_invalid_import_is_422_and_oversized_is_413(server, api):
    bad = {"objects": [{"id": 0, "label": "a", "center": [0, 0, 0], "size": [1, 1, 1], "yaw": 0}],
           "relationships": [{"subject": 0, "predicate": "near", "object": 7}]}
    with server.client() as client:
        api.assert_error(client.post("/v1/scene-graphs/import", json=bad), 422, "invalid_request")
        huge = orjson.dumps({"objects": [], "padding": "x" * (2 << 20)})
        api.assert_error(client.post("/v1/scene-graphs/import", content=huge,
                                     headers={"Content-Type": "application/json"}), 413, "payload_too_large")


def test_health_metrics_and_request_ids(server):
    with server.client() as client:
        assert client.get("/healthz").json() == {"status": "ok"}
        ready = client.get("/readyz").json()
        assert ready["ready"] is True and ready["model"]["name"] == "graphwrit3r-tiny-random"
        response = client.get("/healthz", headers={"X-Request-ID": "abc-123"})
        assert response.headers["x-request-id"] == "abc-123"
        metrics = client.get("/metrics").text
        assert client.get("/docs").status_code == 200
        spec = client.get("/openapi.json").json()
        upload = spec["paths"]["/v1/scene-graphs"]["post"]
        assert "multipart/form-data" in upload["requestBody"]["content"]
        assert {"202", "413", "415", "422", "503", "504"} <= set(upload["responses"])
    for name in ("graphwrit3r_http_requests_total", "graphwrit3r_stage_seconds", "graphwrit3r_queue_depth",
                 "graphwrit3r_tokens_per_second", "graphwrit3r_scene_objects"):
        assert name in metrics
    assert 'route="/healthz"' in metrics
    assert '"request_id": "abc-123"' in server.log() or '"request_id":"abc-123"' in server.log()


def test_viewer_is_served_when_bundled(server):
    from graphwrit3r.server.app import VIEWER_DIR

    if not (VIEWER_DIR / "index.html").is_file():
        pytest.skip("viewer not built")
    with server.client() as client:
        page = client.get("/viewer/")
    assert page.status_code == 200 and "GraphWrit3R" in page.text
