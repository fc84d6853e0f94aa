"""A real ``graphwrit3r serve`` process (tiny random checkpoint) shared by the client tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from graphwrit3r.clients import GraphWriterClient
from graphwrit3r.clients.local_server import LocalServer, shared_test_server, write_demo_scan
from graphwrit3r.schemas import GenerateOptions, SceneGraph

# Small limits: a random model decodes noise, so bound how much of it we wait for. Sampling (not greedy)
# with a seed, so a graph with objects turns up within a few seeds.
# a random model writes boxes the scan does not support: keep them all (grounding: test_grounding_options.py)
FAST_OPTIONS = GenerateOptions(max_objects=4, max_relationships=4, max_new_tokens=400, temperature=1.0, seed=0, min_evidence=None)
SEEDS_TO_TRY = 8


@pytest.fixture(scope="session")
def server() -> LocalServer:
    return shared_test_server()


@pytest.fixture(scope="session")
def sample_scan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_demo_scan(tmp_path_factory.mktemp("scans") / "room.ply")


@pytest.fixture()
def client(server: LocalServer):
    with GraphWriterClient(server.url) as c:
        yield c


@pytest.fixture(scope="session")
def stored_graph(server: LocalServer, sample_scan: Path) -> SceneGraph:
    """One graph with objects, inferred once and stored on the server, for the read-only tests."""
    with GraphWriterClient(server.url) as c:
        for seed in range(SEEDS_TO_TRY):
            graph = c.generate(sample_scan, options=FAST_OPTIONS.model_copy(update={"seed": seed}))
            if graph.objects:
                return graph
    pytest.fail(f"the random model produced no object in {SEEDS_TO_TRY} seeds")
