"""The CLI's remote commands through their entry points: ``graphwrit3r query/export`` and run_remote."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from graphwrit3r.cli import main
from graphwrit3r.clients.cli_common import (
    EXIT_BAD_INPUT,
    EXIT_NOT_FOUND,
    EXIT_SERVER,
    EXIT_USAGE,
)
from graphwrit3r.clients.config import DEFAULT_SERVER_URL, SERVER_ENV, default_server_url
from graphwrit3r.clients.local_server import LocalServer, free_port
from graphwrit3r.clients.remote_infer import run_remote
from graphwrit3r.schemas import SceneGraph
from graphwrit3r.schemas.convert import from_3dssg
from graphwrit3r.schemas.export import glb_node_name
from graphwrit3r.schemas.query import QueryResult

from .conftest import FAST_OPTIONS


def test_default_server_url_comes_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(SERVER_ENV, raising=False)
    assert default_server_url() == DEFAULT_SERVER_URL == "http://127.0.0.1:8000"
    monkeypatch.setenv(SERVER_ENV, "http://example.invalid:9")
    assert default_server_url() == "http://example.invalid:9"


def test_query_command(server: LocalServer, stored_graph: SceneGraph, capsys: pytest.CaptureFixture[str]) -> None:
    label = stored_graph.objects[0].label
    assert main(["query", stored_graph.id, label, "--server", server.url, "--json"]) == 0
    result = QueryResult.model_validate_json(capsys.readouterr().out)
    assert result.graph_id == stored_graph.id and result.objects
    assert main(["query", stored_graph.id, label, "--server", server.url]) == 0
    assert f"graph {stored_graph.id}" in capsys.readouterr().out


def test_query_command_errors(server: LocalServer, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["query", "missing-graph", "chair", "--server", server.url]) == EXIT_NOT_FOUND
    err = capsys.readouterr().err
    assert "[graph_not_found]" in err
    assert json.loads(err.strip().splitlines()[-1])["error"]["code"] == "graph_not_found"
    assert main(["query", "g", "   ", "--server", server.url]) == EXIT_BAD_INPUT  # blank text refused locally
    assert main(["query", "g", "chair", "--server", f"http://127.0.0.1:{free_port()}"]) == EXIT_SERVER


def test_export_command_to_files(server: LocalServer, stored_graph: SceneGraph, tmp_path: Path) -> None:
    trimesh = pytest.importorskip("trimesh")
    out = tmp_path / "nested" / "scene.glb"
    assert main(["export", stored_graph.id, "--format", "glb", "--server", server.url, "-o", str(out)]) == 0
    scene = trimesh.load(out, file_type="glb")
    assert {glb_node_name(o) for o in stored_graph.objects} <= set(scene.graph.nodes_geometry)
    out = tmp_path / "scene.json"
    assert main(["export", stored_graph.id, "--server", server.url, "-o", str(out)]) == 0
    assert SceneGraph.model_validate_json(out.read_text()) == stored_graph
    assert not list(tmp_path.glob("*.part"))
    assert main(["export", "missing", "--format", "graphml", "--server", server.url, "-o", str(out)]) == EXIT_NOT_FOUND


def test_export_3dssg_unpacks_the_benchmark_files_into_a_folder(server: LocalServer, stored_graph: SceneGraph,
                                                              tmp_path: Path) -> None:
    folder = tmp_path / "scan"
    assert main(["export", stored_graph.id, "-f", "3dssg", "--server", server.url, "-o", f"{folder}/"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["objects.json", "relationships.json"]
    back = from_3dssg(json.loads((folder / "objects.json").read_text()),
                      json.loads((folder / "relationships.json").read_text()))
    assert [o.label for o in back.objects] == [o.label for o in stored_graph.objects]
    assert len(back.relationships) == len(stored_graph.relationships)
    zipped = tmp_path / "scan.3dssg.zip"
    assert main(["export", stored_graph.id, "-f", "3dssg", "--server", server.url, "-o", str(zipped)]) == 0
    assert zipped.read_bytes().startswith(b"PK")


def test_export_dot_names_the_file_after_the_graph(server: LocalServer, stored_graph: SceneGraph, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["export", stored_graph.id, "-f", "graphml", "--server", server.url, "-o", "."]) == 0
    assert (tmp_path / f"{stored_graph.id}.graphml").read_bytes().startswith(b"<?xml")


def test_console_script_exports_to_stdout(server: LocalServer, stored_graph: SceneGraph) -> None:
    """The installed ``graphwrit3r`` entry point, in its own process, with the server from the env."""
    script = shutil.which("graphwrit3r", path=str(Path(sys.executable).parent)) or shutil.which("graphwrit3r")
    if script is None:
        pytest.skip("the graphwrit3r console script is not installed")
    env = {**os.environ, SERVER_ENV: server.url}
    done = subprocess.run([script, "export", stored_graph.id, "--format", "graphml"], env=env,
                          capture_output=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr.decode()
    assert done.stdout.startswith(b"<?xml") and f'"n{stored_graph.objects[0].id}"'.encode() in done.stdout


def test_run_remote_writes_the_graph(server: LocalServer, sample_scan: Path, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "graph.json"
    assert run_remote(server.url, sample_scan, None, FAST_OPTIONS, out, progress=True) == 0
    graph = SceneGraph.model_validate_json(out.read_text())
    assert graph.inputs[0].modality == "point_cloud"
    assert f"graph {graph.id}" in capsys.readouterr().err
    assert run_remote(server.url, sample_scan, None, {"max_objects": 2, "max_new_tokens": 300}, None) == 0
    assert SceneGraph.model_validate_json(capsys.readouterr().out).id


SAMPLES = Path(__file__).resolve().parents[3] / "shared" / "samples" / "splats"


def test_infer_command_with_server(server: LocalServer, sample_scan: Path, tmp_path: Path) -> None:
    """``graphwrit3r infer SCAN --server URL`` goes through run_remote."""
    out = tmp_path / "remote.json"
    options = FAST_OPTIONS.model_dump_json(exclude_defaults=True)
    assert main(["infer", str(sample_scan), "--server", server.url, "--options", options, "-o", str(out)]) == 0
    assert SceneGraph.model_validate_json(out.read_text()).inputs[0].modality == "point_cloud"


@pytest.mark.skipif(not SAMPLES.exists(), reason="shared splat samples are not here")
def test_run_remote_sends_a_lone_splat_file_as_gaussians(server: LocalServer, tmp_path: Path) -> None:
    out = tmp_path / "splat.json"
    assert run_remote(server.url, SAMPLES / "fruit_drops_minimal.3dgs.ply", None, FAST_OPTIONS, out) == 0
    assert SceneGraph.model_validate_json(out.read_text()).inputs[0].modality == "gaussians"


def test_run_remote_errors(server: LocalServer, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_remote(server.url, tmp_path / "missing.ply", None, None, None) == EXIT_BAD_INPUT
    assert run_remote(server.url, None, None, {"max_objects": -3}, None) == EXIT_BAD_INPUT
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"not a scan at all")
    assert run_remote(server.url, bad, None, None, tmp_path / "out.json") == EXIT_BAD_INPUT  # 415 at upload
    assert not (tmp_path / "out.json").exists()
    assert run_remote(f"http://127.0.0.1:{free_port()}", bad, None, None, None) == EXIT_SERVER
    assert "[connection_failed]" in capsys.readouterr().err


def test_binary_export_refuses_a_terminal(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    class FakeTty(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr(sys, "stdout", FakeTty())
    assert main(["export", "g", "--format", "glb", "--server", "http://127.0.0.1:1"]) == EXIT_USAGE
