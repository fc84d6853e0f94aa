"""``graphwrit3r list / delete / query / infer --server`` as a user runs them: subprocesses against a real server."""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
from pathlib import Path

import pytest

from graphwrit3r.cli_output import EXIT_BROKEN_PIPE, EXIT_NOT_FOUND, EXIT_OK, EXIT_SERVER
from graphwrit3r.clients import GraphWriterClient
from graphwrit3r.clients.config import SERVER_ENV
from graphwrit3r.clients.local_server import LocalServer, free_port
from graphwrit3r.schemas import SceneGraph

from .conftest import FAST_OPTIONS


def graphwrit3r(*args: str, server: LocalServer | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, **({SERVER_ENV: server.url} if server else {})}
    return subprocess.run([sys.executable, "-m", "graphwrit3r", *args], capture_output=True, text=True, env=env,
                          timeout=180)


def last_error(stderr: str) -> dict:
    return json.loads(stderr.strip().splitlines()[-1])["error"]


@pytest.fixture()
def imported_id(server: LocalServer, stored_graph: SceneGraph) -> str:
    """A fresh copy of the stored graph under a new id, so deleting it leaves the shared one alone."""
    with GraphWriterClient(server.url) as client:
        return client.import_graph(stored_graph.model_dump(mode="json", exclude={"id"})).id


def test_list_shows_stored_graphs(server: LocalServer, stored_graph: SceneGraph, imported_id: str) -> None:
    done = graphwrit3r("list", "--json", server=server)
    assert done.returncode == EXIT_OK, done.stderr
    rows = [json.loads(line) for line in done.stdout.splitlines()]
    by_id = {row["id"]: row for row in rows}
    assert by_id[imported_id]["source"] == "import" and by_id[stored_graph.id]["source"] == "inference"
    assert by_id[stored_graph.id]["object_count"] == len(stored_graph.objects)
    assert rows[0]["id"] == imported_id  # newest first
    done = graphwrit3r("list", "--limit", "1", "--server", server.url)
    assert done.returncode == EXIT_OK and done.stdout.startswith(imported_id) and len(done.stdout.splitlines()) == 1


def test_delete_then_delete_again(server: LocalServer, imported_id: str) -> None:
    done = graphwrit3r("delete", imported_id, server=server)
    assert (done.returncode, done.stdout) == (EXIT_OK, f"deleted {imported_id}\n")
    assert imported_id not in graphwrit3r("list", server=server).stdout
    done = graphwrit3r("delete", imported_id, server=server)
    assert done.returncode == EXIT_NOT_FOUND and done.stdout == ""
    assert last_error(done.stderr) | {"message": ""} == {"code": "graph_not_found", "message": "", "status": 404,
                                                         **({"details": last_error(done.stderr)["details"]}
                                                            if "details" in last_error(done.stderr) else {})}
    done = graphwrit3r("delete", imported_id, "--missing-ok", server=server)
    assert done.returncode == EXIT_OK and "not stored" in done.stderr


def test_unreachable_server_is_exit_4() -> None:
    for argv in (["list"], ["delete", "g"], ["query", "g", "chair"], ["export", "g"]):
        done = graphwrit3r(*argv, "--server", f"http://127.0.0.1:{free_port()}")
        assert done.returncode == EXIT_SERVER, argv
        assert done.stdout == "" and last_error(done.stderr)["code"] == "connection_failed"


def test_query_json_into_a_closed_pipe(server: LocalServer, stored_graph: SceneGraph) -> None:
    """``graphwrit3r query ID chair --json | head -0``: no BrokenPipeError traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "graphwrit3r", "query", stored_graph.id, "chair", "--json",
                             "--server", server.url], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    stderr = proc.stderr.read().decode()
    assert proc.wait(120) == EXIT_BROKEN_PIPE and "Traceback" not in stderr


def run_on_a_terminal(argv: list[str]) -> tuple[int, str, str]:
    """Run with stderr on a pseudo-terminal (so the progress display turns on); returns (code, stdout, tty text)."""
    leader, follower = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "graphwrit3r", *argv], stdout=subprocess.PIPE, stderr=follower)
    os.close(follower)
    chunks = []
    while True:
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # EIO: the child closed its end
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(leader)
    stdout = proc.stdout.read().decode()
    return proc.wait(60), stdout, b"".join(chunks).decode(errors="replace")


def test_remote_infer_shows_stages_and_objects_on_a_terminal(server: LocalServer, sample_scan: Path) -> None:
    """The bar counts stages (not tokens) and each decoded object gets a line; ``-q`` silences it all."""
    for seed in range(8):  # the random model decodes noise: find a seed whose graph has objects
        options = FAST_OPTIONS.model_copy(update={"seed": seed}).model_dump_json(exclude_defaults=True)
        code, stdout, tty = run_on_a_terminal(["infer", str(sample_scan), "--server", server.url, "--options", options])
        assert code == EXIT_OK, tty
        graph = SceneGraph.model_validate_json(stdout)
        if graph.objects:
            break
    assert graph.objects, "no seed gave a graph with objects"
    assert "/7 stages" in tty and "decode" in tty and "tok" not in tty
    assert f"{len(graph.objects)} objects" in tty
    for obj in graph.objects:
        assert f"object #{obj.id} {obj.label}" in tty
    code, stdout, tty = run_on_a_terminal(["infer", str(sample_scan), "--server", server.url, "--options", options, "-q"])
    assert code == EXIT_OK and SceneGraph.model_validate_json(stdout).objects and tty == ""
    done = graphwrit3r("infer", str(sample_scan), "--server", server.url, "--options", options)  # stderr is a pipe
    assert done.returncode == EXIT_OK and "stages" not in done.stderr and "object #" not in done.stderr


def test_local_infer_shows_its_stages_on_a_terminal(server: LocalServer, sample_scan: Path) -> None:
    """In-process ``infer`` (the server's random checkpoint, no server involved): read, load, ... on the terminal."""
    checkpoint = server.data_dir / "random-ckpt"
    options = FAST_OPTIONS.model_dump_json(exclude_defaults=True)
    code, stdout, tty = run_on_a_terminal(["infer", str(sample_scan), "--model", str(checkpoint), "--options", options])
    assert code == EXIT_OK, tty
    graph = SceneGraph.model_validate_json(stdout)
    assert "/6 stages" in tty
    for stage in ("read", "load", "voxelize", "encode", "decode"):
        assert stage in tty
    assert f"graph: {len(graph.objects)} objects" in tty
    code, stdout, tty = run_on_a_terminal(["infer", str(sample_scan), "--model", str(checkpoint), "--options", options,
                                           "--quiet"])
    assert code == EXIT_OK and SceneGraph.model_validate_json(stdout) and tty == ""
