"""GraphWriterClient against a real server process: upload, stream, fetch, list, export, query, delete."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from graphwrit3r.clients import GraphWriterClient, JobFailedError, NotFoundError, ServerError, TransportError
from graphwrit3r.clients.config import ClientConfig
from graphwrit3r.clients.local_server import LocalServer, free_port
from graphwrit3r.schemas import SceneGraph
from graphwrit3r.schemas.api import JobEventType, JobStatus
from graphwrit3r.schemas.export import glb_node_name

from .conftest import FAST_OPTIONS


def test_health_and_ready(client: GraphWriterClient) -> None:
    assert client.health().status == "ok"
    state = client.ready()
    assert state.ready and state.model is not None


def test_generate_streams_objects_before_the_final_graph(client: GraphWriterClient, sample_scan: Path) -> None:
    seen = []
    graph = client.generate(sample_scan, options=FAST_OPTIONS, on_event=seen.append)
    kinds = [e.type for e in seen]
    assert kinds[-1] is JobEventType.GRAPH
    assert [e.seq for e in seen] == sorted(e.seq for e in seen)
    streamed = [e.data["object"]["id"] for e in seen if e.type is JobEventType.OBJECT]
    assert streamed == [o.id for o in graph.objects]
    assert len(graph.objects) <= FAST_OPTIONS.max_objects
    assert graph.inputs and graph.inputs[0].modality == "point_cloud"
    assert client.get_graph(graph.id) == graph  # the stored copy is what the stream delivered


def test_generate_blocking_and_submit_then_wait(client: GraphWriterClient, sample_scan: Path) -> None:
    graph = client.generate_blocking(sample_scan.read_bytes(), options=FAST_OPTIONS)
    assert isinstance(graph, SceneGraph) and graph.model.name == "graphwrit3r-tiny-random"
    accepted = client.submit(("room.ply", io.BytesIO(sample_scan.read_bytes())), options=FAST_OPTIONS)
    assert accepted.job_id and accepted.events_url.endswith("/events")
    waited = client.wait(accepted.job_id)
    job = client.get_job(accepted.job_id)
    assert job.status is JobStatus.SUCCEEDED and job.graph_id == waited.id
    # a stream opened after the job finished replays enough to get the graph again
    assert client.wait(accepted.job_id).id == waited.id


def test_list_iterate_export_import_delete(client: GraphWriterClient, stored_graph: SceneGraph) -> None:
    ids = [s.id for s in client.iter_graphs(page_size=1)]
    assert stored_graph.id in ids and len(ids) == len(set(ids))
    page = client.list_graphs(limit=1)
    assert len(page.items) == 1 and page.total >= 1
    trimesh = pytest.importorskip("trimesh")
    glb = client.export(stored_graph.id, "glb")
    scene = trimesh.load(io.BytesIO(glb), file_type="glb")
    assert {glb_node_name(o) for o in stored_graph.objects} <= set(scene.graph.nodes_geometry)
    assert client.export(stored_graph.id, "graphml").startswith(b"<?xml")
    assert SceneGraph.model_validate_json(client.export(stored_graph.id, "json")) == stored_graph
    imported = client.import_graph(stored_graph.model_copy(update={"id": "imported-copy"}))
    assert imported.graph.objects == stored_graph.objects
    client.delete_graph(imported.id)
    with pytest.raises(NotFoundError) as info:
        client.get_graph(imported.id)
    assert info.value.code == "graph_not_found" and info.value.status == 404


def test_query_and_search(client: GraphWriterClient, stored_graph: SceneGraph) -> None:
    label = stored_graph.objects[0].label
    result = client.query(stored_graph.id, label)
    assert result.graph_id == stored_graph.id
    assert any(hit.object.label == label for hit in result.objects)
    found = client.search({"text": label, "graph_ids": [stored_graph.id]})
    assert found.searched == 1 and [g.graph_id for g in found.graphs] == [stored_graph.id]


def test_server_errors_carry_the_server_code(client: GraphWriterClient, tmp_path: Path) -> None:
    bad = tmp_path / "broken.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nend_header\n\x00")
    with pytest.raises(ServerError) as info:
        client.generate(bad, options=FAST_OPTIONS)
    assert info.value.status in (413, 415, 422) and info.value.code not in ("", "http_422")
    with pytest.raises(NotFoundError) as info:
        client.get_job("no-such-job")
    assert info.value.code == "job_not_found"
    with pytest.raises(NotFoundError):
        client.wait("no-such-job")


def test_cancel_a_job(client: GraphWriterClient, sample_scan: Path) -> None:
    accepted = client.submit(sample_scan, options={**FAST_OPTIONS.model_dump(), "max_new_tokens": 4000})
    state = client.cancel_job(accepted.job_id)
    assert state.id == accepted.job_id
    try:
        client.wait(accepted.job_id)
    except JobFailedError as exc:  # cancelled before it finished (the usual case)
        assert exc.code == "cancelled" and exc.job_id == accepted.job_id
    else:  # it finished first on a fast machine; cancelling a finished job changes nothing
        assert client.get_job(accepted.job_id).status is JobStatus.SUCCEEDED


def test_unreachable_server_is_a_typed_transport_error() -> None:
    config = ClientConfig(connect_timeout_s=1.0, request_timeout_s=2.0)
    with GraphWriterClient(f"http://127.0.0.1:{free_port()}", config=config) as client, \
            pytest.raises(TransportError) as info:
        client.health()
    assert info.value.code == "connection_failed"


def test_local_server_reports_a_failed_start(tmp_path: Path) -> None:
    from graphwrit3r.clients.errors import GraphWriterError

    with pytest.raises(GraphWriterError) as info:
        LocalServer(tmp_path / "model", extra_args=("--config", str(tmp_path / "missing.toml"))).start()
    assert info.value.code == "server_failed"
