"""Query words that name a kind find its compounds: "table" -> coffee / dining / side tables.

A test set of such queries over one hand-built room, with the real MiniLM embedder.
"""

from __future__ import annotations

import pytest

from graphwrit3r.model.query.kinds import KIND_SCORE, is_kind_of
from graphwrit3r.schemas.query import QueryRequest

from .conftest import build_graph

ROOM = [
    ("table", (1.0, 1.0, 0.7)),  # 0
    ("coffee table", (2.0, 1.0, 0.4)),  # 1
    ("dining table", (3.0, 1.0, 0.7)),  # 2
    ("side table", (4.0, 1.0, 0.5)),  # 3
    ("table lamp", (4.0, 1.0, 0.9)),  # 4
    ("floor lamp", (0.5, 3.0, 0.8)),  # 5
    ("tv", (2.0, 3.0, 1.2)),  # 6
    ("tv stand", (2.0, 3.0, 0.4)),  # 7
    ("office chair", (3.0, 2.0, 0.5)),  # 8
    ("chair", (3.2, 2.0, 0.5)),  # 9
    ("kitchen cabinet", (5.0, 0.3, 0.5)),  # 10
    ("cabinet door", (5.0, 0.3, 0.5)),  # 11
    ("cup", (2.0, 1.0, 0.5)),  # 12
    ("book", (3.0, 1.0, 0.8)),  # 13
    ("wall", (0.0, 2.0, 1.5)),  # 14
]
RELATIONSHIPS = [(12, "standing on", 1), (13, "lying on", 2), (4, "standing on", 3), (7, "standing on", 14)]

# query -> (labels that must be found, labels that must not be)
QUERY_SET = {
    "table": ({"table", "coffee table", "dining table", "side table"}, {"table lamp", "cup", "wall"}),
    "where are the tables": ({"table", "coffee table", "dining table", "side table"}, {"table lamp"}),
    "lamp": ({"table lamp", "floor lamp"}, {"table", "coffee table"}),
    "tv": ({"tv"}, {"tv stand"}),
    "chairs": ({"chair", "office chair"}, {"table"}),
    "cabinet": ({"kitchen cabinet"}, {"table", "chair"}),
    "coffee table": ({"coffee table"}, {"dining table", "side table"}),
}


@pytest.fixture(scope="module")
def room():
    return build_graph(ROOM, RELATIONSHIPS, graph_id="kinds-room")


@pytest.mark.parametrize("text", list(QUERY_SET))
def test_kind_queries(engine, room, text: str) -> None:
    found, absent = QUERY_SET[text]
    labels = [h.object.label for h in engine.query(room, QueryRequest(text=text, top_k=50)).objects]
    assert found <= set(labels), labels
    assert not absent & set(labels), labels


def test_the_exact_label_ranks_first_and_kinds_score_the_floor(engine, room) -> None:
    hits = engine.query(room, QueryRequest(text="table", top_k=50)).objects
    assert hits[0].object.label == "table" and hits[0].score == pytest.approx(1.0, abs=1e-3)
    kinds = [h for h in hits if h.object.label in {"coffee table", "dining table", "side table"}]
    assert [h.object.label for h in hits[1:4]] == [h.object.label for h in kinds]  # kinds before neighbours
    assert all(h.score >= KIND_SCORE - 1e-4 for h in kinds)


def test_an_object_slot_takes_kinds_too(engine, room) -> None:
    """ "what is on the table": the cup on the coffee table and the book on the dining table."""
    result = engine.query(room, QueryRequest(text="what is on the table", top_k=50))
    assert result.parsed.mode == "pattern" and result.parsed.object == "table"
    assert {"cup", "book"} <= {h.object.label for h in result.objects}


def test_an_explicit_threshold_above_the_floor_keeps_only_exact_labels(engine, room) -> None:
    labels = {h.object.label for h in engine.query(room, QueryRequest(text="table", threshold=0.9)).objects}
    assert labels == {"table"}


def test_search_across_graphs_finds_kinds(engine, room) -> None:
    from graphwrit3r.schemas.query import SearchRequest

    other = build_graph([("bed", (1, 1, 0.4)), ("side table", (2, 1, 0.5))], [], graph_id="bedroom")
    result = engine.search([room, other], SearchRequest(text="table"))
    assert {g.graph_id for g in result.graphs} == {"kinds-room", "bedroom"}


@pytest.mark.parametrize(
    ("label", "phrase", "expected"),
    [
        ("coffee table", "table", True),
        ("coffee tables", "table", True),
        ("Dining-Table", "tables", True),
        ("round dining table", "dining table", True),
        ("table", "table", False),  # the same word is the embedding's job
        ("table lamp", "table", False),
        ("tv stand", "tv", False),
        ("side table", "coffee table", False),
        ("bookshelves", "shelf", False),  # one word: no compound
        ("kitchen shelves", "shelf", True),
        ("", "table", False),
        ("coffee table", "", False),
    ],
)
def test_is_kind_of(label: str, phrase: str, expected: bool) -> None:
    assert is_kind_of(label, phrase) is expected
