"""Cross-graph search: which graphs hold a match, with their matching elements."""

from __future__ import annotations

import pytest

from graphwrit3r.model.query import QueryConfig, QueryEngine, QueryError
from graphwrit3r.model.query.text_embedding import TextEmbedder
from graphwrit3r.schemas.query import SearchRequest

from .conftest import build_graph


@pytest.fixture(scope="module")
def corpus(living_room):
    bedroom = build_graph(
        [("bed", (1, 1, 0.4)), ("sofa", (3, 1, 0.4)), ("floor", (2, 2, 0)), ("lamp", (3.2, 1, 0.6))],
        [(0, "standing on", 2), (1, "standing on", 2), (3, "close by", 1)],
        graph_id="bedroom",
    )
    kitchen = build_graph(
        [("kettle", (1, 1, 1)), ("counter", (1, 1, 0.9)), ("tv", (2, 2, 1.5)), ("chair", (2, 1, 0.5))],
        [(0, "standing on", 1), (3, "facing", 2)],
        graph_id="kitchen",
    )
    return [bedroom, living_room, kitchen]


def test_sofa_facing_a_tv_finds_only_the_scan_that_has_one(engine, corpus):
    result = engine.search(corpus, SearchRequest(text="which scans have a sofa facing a tv"))
    assert result.searched == 3 and result.matched == 1
    assert [g.graph_id for g in result.graphs] == ["living-room"]
    hit = result.graphs[0]
    assert [r.text for r in hit.relationships] == ["sofa facing tv"]
    assert hit.objects[0].object.label == "sofa" and hit.score == pytest.approx(1.0, abs=1e-3)


def test_label_search_ranks_graphs_by_their_best_hit(engine, corpus):
    result = engine.search(corpus, SearchRequest(text="couch"))
    assert {g.graph_id for g in result.graphs} == {"bedroom", "living-room"}
    assert all(g.objects[0].object.label == "sofa" for g in result.graphs)
    assert [g.graph_id for g in result.graphs] == sorted(
        g.graph_id for g in result.graphs
    )  # equal scores: by id


@pytest.mark.parametrize(
    "request_json",
    [
        {"text": "everything standing on the floor"},
        {"text": "couch", "threshold": 0.4},
        {"text": "lamp near the sofa", "within": {"center": (3, 1, 0.5), "radius": 1.0}},
        {"inside": {"min": (0, 0, 0), "max": (2, 2, 2)}},
        {"pattern": {}},
    ],
)
def test_search_equals_per_graph_query(corpus, request_json):
    """The merged, whole-vocabulary search path gives the same hits as one-graph queries."""
    engine = QueryEngine(QueryConfig(search_triplets=True), TextEmbedder.shared())
    request = SearchRequest.model_validate(request_json | {"top_k": 50})
    searched = {g.graph_id: g for g in engine.search(corpus, request).graphs}
    for graph in corpus:
        single = engine.query(graph, request)
        if not single.relationships and not single.objects:
            assert graph.id not in searched
            continue
        assert [r.model_dump() for r in single.relationships] == [
            r.model_dump() for r in searched[graph.id].relationships
        ]
        assert [o.model_dump() for o in single.objects] == [
            o.model_dump() for o in searched[graph.id].objects
        ]


def test_graph_ids_and_max_graphs_limit_the_search(engine, corpus):
    only = engine.search(corpus, SearchRequest(text="sofa", graph_ids=["bedroom", "missing"]))
    assert only.searched == 1 and [g.graph_id for g in only.graphs] == ["bedroom"]
    capped = engine.search(corpus, SearchRequest(text="sofa", max_graphs=1))
    assert capped.matched == 2 and len(capped.graphs) == 1


def test_unrelated_search_matches_no_graph(engine, corpus):
    result = engine.search(corpus, SearchRequest(text="quantum physics"))
    assert result.graphs == [] and result.matched == 0 and result.searched == 3


def test_spatial_search_and_empty_corpus(engine, corpus):
    result = engine.search(corpus, SearchRequest(within={"center": (1, 1, 1), "radius": 0.2}))
    assert [g.graph_id for g in result.graphs] == ["kitchen"]
    assert [o.object.label for o in result.graphs[0].objects] == ["kettle", "counter"]
    assert engine.search([], SearchRequest(text="sofa")).searched == 0


def test_search_limits_are_typed_errors(corpus):
    embedder = TextEmbedder.shared()
    with pytest.raises(QueryError) as info:
        QueryEngine(QueryConfig(max_search_graphs=2), embedder).search(corpus, SearchRequest(text="sofa"))
    assert info.value.code == "too_many_graphs"
    with pytest.raises(QueryError) as info:
        QueryEngine(QueryConfig(max_vocabulary=8), embedder).search(corpus, SearchRequest(text="sofa"))
    assert info.value.code == "vocabulary_full"


def test_small_vocabulary_resets_but_single_queries_still_answer(corpus):
    engine = QueryEngine(QueryConfig(max_vocabulary=12), TextEmbedder.shared())
    for graph in corpus:
        if len({o.label for o in graph.objects} | {r.predicate for r in graph.relationships}) > 12:
            continue
        result = engine.query(graph, SearchRequest(text="sofa"))
        assert [o.object.label for o in result.objects] == (["sofa"] if graph.id == "bedroom" else [])


def test_repeated_search_reuses_arrays_and_sees_a_changed_corpus(engine, corpus):
    request = SearchRequest(text="couch")
    first = engine.search(corpus, request)
    assert engine.search(corpus, request).model_dump() == first.model_dump()
    fewer = engine.search(corpus[:1], request)
    assert [g.graph_id for g in fewer.graphs] == ["bedroom"] and fewer.searched == 1
    extra = build_graph([("couch", (0, 0, 0))], [], graph_id="den")
    grown = engine.search([*corpus, extra], request)
    assert grown.graphs[0].graph_id == "den" and grown.matched == 3


def test_search_sees_an_edit_after_forget(engine):
    graphs = [
        build_graph([("sofa", (0, 0, 0)), ("tv", (1, 0, 0))], [(0, "facing", 1)], graph_id=f"e{i}")
        for i in range(2)
    ]
    assert engine.search(graphs, SearchRequest(text="couch")).matched == 2
    graphs[1].objects[0].label = "lamp"
    engine.forget("e1")
    assert [g.graph_id for g in engine.search(graphs, SearchRequest(text="couch")).graphs] == ["e0"]


def test_label_search_skips_triplets_unless_configured(engine, corpus):
    result = engine.search(corpus, SearchRequest(text="couch"))
    assert "triplet" not in result.thresholds
    assert all(g.relationships == [] for g in result.graphs)
    single = engine.query(corpus[1], SearchRequest(text="couch"))
    assert "triplet" in single.thresholds and single.relationships
