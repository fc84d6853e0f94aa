"""The embedder loads, and the engine answers, with every network call refused."""

from __future__ import annotations

import socket

import pytest

from graphwrit3r.model.query import QueryEngine
from graphwrit3r.model.query.text_embedding import TextEmbedder
from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.query import QueryRequest


def _refuse(*args, **kwargs):
    raise OSError("network disabled by test_offline")


@pytest.fixture
def no_network(monkeypatch):
    monkeypatch.setattr(socket.socket, "connect", _refuse)
    monkeypatch.setattr(socket.socket, "connect_ex", _refuse)
    monkeypatch.setattr(socket, "create_connection", _refuse)
    monkeypatch.setattr(socket, "getaddrinfo", _refuse)


def test_engine_loads_a_fresh_embedder_and_queries_with_networking_disabled(no_network):
    with pytest.raises(OSError):
        socket.create_connection(("pypi.org", 443), timeout=1)
    engine = QueryEngine(embedder=TextEmbedder())  # a new model load, not the shared instance
    graph = SceneGraph(
        objects=[
            {"id": 0, "label": "sofa", "center": [0, 0, 0], "size": [1, 1, 1], "yaw": 0.0},
            {"id": 1, "label": "tv", "center": [2, 0, 1], "size": [1, 1, 1], "yaw": 0.0},
        ],
        relationships=[{"subject": 0, "predicate": "facing", "object": 1}],
    )
    result = engine.query(graph, QueryRequest(text="couch facing the television"))
    assert [r.text for r in result.relationships] == ["sofa facing tv"]
