"""End-to-end queries with the real offline MiniLM embedder on hand-built scenes."""

from __future__ import annotations

import pytest

from graphwrit3r.model.query import QueryConfig, QueryEngine, QueryError
from graphwrit3r.model.query.text_embedding import TextEmbedder
from graphwrit3r.schemas.query import QueryRequest

from .conftest import LIVING_ROOM_OBJECTS, build_graph

ON_THE_SHELF = {"book", "vase", "box"}  # lying on / standing on / supported by the shelf


def _labels(hits) -> list[str]:
    return [h.object.label for h in hits]


def test_everything_on_the_shelf_ranks_exactly_the_supported_items_first(engine, living_room):
    result = engine.query(living_room, QueryRequest(text="Show me everything on the shelf"))
    assert (
        result.parsed.mode == "pattern"
        and result.parsed.predicate == "on"
        and result.parsed.object == "shelf"
    )
    top = result.objects[: len(ON_THE_SHELF)]
    assert set(_labels(top)) == ON_THE_SHELF
    assert all(h.score > other.score for h in top for other in result.objects[len(ON_THE_SHELF) :])
    assert {r.relationship.predicate for r in result.relationships[:3]} == {
        "lying on",
        "standing on",
        "supported by",
    }
    assert all(r.object.label == "shelf" for r in result.relationships[:3])
    # "box close by shelf" and "shelf standing on floor" are not "on the shelf"
    assert all(
        not (r.text.startswith("box close by") or r.text.startswith("shelf")) for r in result.relationships
    )


def test_explanations_name_the_slot_the_phrase_and_the_similarity(engine, living_room):
    result = engine.query(living_room, QueryRequest(text="everything on the shelf"))
    book = next(h for h in result.objects if h.object.label == "book")
    why = {w.slot: w for w in book.why}
    assert why["predicate"].query == "on" and why["predicate"].matched == "lying on"
    assert why["predicate"].via == "lying on" and why["predicate"].similarity == pytest.approx(1.0, abs=1e-3)
    assert why["object"].matched == "shelf" and why["object"].similarity >= result.thresholds["object"]
    assert book.relationship is not None and book.relationship.predicate == "lying on"


def test_results_carry_boxes(engine, living_room):
    result = engine.query(living_room, QueryRequest(text="where is the kettle"))
    kettle = result.objects[0]
    assert kettle.object.label == "kettle"
    assert kettle.object.center == LIVING_ROOM_OBJECTS[9][1]
    assert kettle.object.size == (0.4, 0.3, 0.2) and kettle.object.yaw == 0.25
    for rel in result.relationships:
        assert rel.subject.size and rel.object.center
        assert "kettle" in rel.text


@pytest.mark.parametrize(
    ("text", "expected"),
    [("couch", "sofa"), ("television", "tv"), ("seat", "chair"), ("bookcase", "shelf")],
)
def test_synonym_labels_match(engine, living_room, text, expected):
    result = engine.query(living_room, QueryRequest(text=text))
    assert result.parsed.mode == "label"
    assert _labels(result.objects)[0] == expected
    assert result.objects[0].why[0].slot == "label" and result.objects[0].why[0].matched == expected


def test_beside_finds_close_by(engine, living_room):
    result = engine.query(living_room, QueryRequest(text="what is beside the window"))
    assert _labels(result.objects) == ["chair"]
    assert result.relationships[0].relationship.predicate == "close by"
    assert result.relationships[0].why[0].via == "close by"
    structured = engine.query(living_room, QueryRequest(pattern={"subject": "chair", "predicate": "beside"}))
    assert [r.text for r in structured.relationships] == ["chair close by window"]


def test_couch_facing_television_matches_by_meaning_in_every_slot(engine, living_room):
    result = engine.query(living_room, QueryRequest(text="a couch facing the television"))
    assert [r.text for r in result.relationships] == ["sofa facing tv"]
    sims = {w.slot: w.similarity for w in result.relationships[0].why}
    assert sims["subject"] > 0.8 and sims["object"] > 0.9


@pytest.mark.parametrize("text", ["quantum physics", "spaceship engine", "a banana", "tax return forms"])
def test_unrelated_queries_return_nothing_above_threshold(engine, living_room, text):
    result = engine.query(living_room, QueryRequest(text=text))
    assert result.objects == [] and result.relationships == []
    assert result.total_objects == 0 and result.total_relationships == 0


def test_unrelated_object_in_a_pattern_returns_nothing(engine, living_room):
    result = engine.query(living_room, QueryRequest(text="everything on the spaceship"))
    assert result.objects == [] and result.relationships == []


def test_lexicon_predicates_do_not_match_their_opposites(engine, living_room):
    under = engine.query(living_room, QueryRequest(pattern={"predicate": "under", "object": "shelf"}))
    assert under.relationships == []


def test_unknown_predicate_phrase_falls_back_to_embedding_similarity(engine, living_room):
    result = engine.query(living_room, QueryRequest(pattern={"predicate": "resting upon", "object": "shelf"}))
    assert result.thresholds["predicate"] == QueryConfig().predicate_threshold
    assert result.relationships and result.relationships[0].text == "book lying on shelf"


def test_whole_triplet_fallback_for_text_without_a_predicate(engine, living_room):
    result = engine.query(living_room, QueryRequest(text="books shelved"))
    assert result.relationships[0].text == "book lying on shelf"
    assert result.relationships[0].why[0].slot == "triplet"


def test_threshold_override_applies_to_every_slot(engine, living_room):
    loose = engine.query(living_room, QueryRequest(text="couch", threshold=0.5))
    assert loose.thresholds == {"label": 0.5, "triplet": 0.5}
    assert "chair" in _labels(loose.objects) and _labels(loose.objects)[0] == "sofa"
    strict = engine.query(living_room, QueryRequest(text="couch", threshold=0.95))
    assert strict.objects == []


def test_top_k_limits_hits_but_totals_count_all(engine, living_room):
    result = engine.query(living_room, QueryRequest(pattern={"predicate": "standing on"}, top_k=2))
    # "standing on" expands to the whole "on" family: 6 standing on + 2 lying on + 1 supported by
    assert len(result.relationships) == 2 and result.total_relationships == 9
    assert len(result.objects) == 2 and result.total_objects == 9  # one answer object per distinct subject
    assert [r.relationship.predicate for r in result.relationships] == ["standing on", "standing on"]
    assert [h.relationship.predicate for h in result.objects] == ["standing on", "standing on"]


def test_spatial_filters_restrict_answers(engine, living_room):
    near_shelf = {"center": (0.5, 0.2, 1.4), "radius": 0.25}
    result = engine.query(living_room, QueryRequest(text="everything on the shelf", within=near_shelf))
    assert set(_labels(result.objects)) == {"book", "vase"}
    assert any(w.slot == "within" and w.distance is not None for w in result.objects[0].why)
    inside = {"min": (0.0, 0.0, 1.05), "max": (1.0, 1.0, 1.2)}
    boxed = engine.query(living_room, QueryRequest(text="everything on the shelf", inside=inside))
    assert _labels(boxed.objects) == ["box"]


def test_spatial_only_query_returns_objects_nearest_first(engine, living_room):
    result = engine.query(living_room, QueryRequest(within={"center": (1.0, 3.0, 0.9), "radius": 0.3}))
    assert result.parsed.mode == "spatial"
    assert _labels(result.objects) == ["kettle", "cup", "table"]
    assert [w.distance for w in result.objects[0].why] == [pytest.approx(0.1, abs=1e-3)]
    assert all(r.subject.label in {"kettle", "cup", "table"} for r in result.relationships)


def _with_evidence(graph, scores: dict[str, float]):
    """``graph`` with grounding evidence on the objects named in ``scores`` (the others stay unscored)."""
    objects = [o.model_copy(update={"evidence": scores.get(o.label)}) for o in graph.objects]
    return graph.model_copy(update={"id": f"{graph.id}-evidence", "objects": objects})


def test_evidence_bounds_keep_well_backed_or_doubtful_objects(engine, living_room):
    graph = _with_evidence(living_room, {"book": 0.9, "vase": 0.2, "box": 0.55})
    backed = engine.query(graph, QueryRequest(text="everything on the shelf", min_evidence=0.5))
    assert set(_labels(backed.objects)) == {"book", "box"}
    doubtful = engine.query(graph, QueryRequest(max_evidence=0.5))  # a filter alone is a query
    assert doubtful.parsed.mode == "spatial" and _labels(doubtful.objects) == ["vase"]
    assert [w.slot for w in doubtful.objects[0].why] == ["evidence"] and "0.20" in doubtful.objects[0].why[0].matched
    band = engine.query(graph, QueryRequest(min_evidence=0.5, max_evidence=0.6))
    assert _labels(band.objects) == ["box"]


def test_evidence_bounds_are_validated():
    with pytest.raises(ValueError, match="min_evidence must be <= max_evidence"):
        QueryRequest(min_evidence=0.7, max_evidence=0.3)
    with pytest.raises(ValueError):
        QueryRequest(min_evidence=1.5)


def test_all_wildcard_pattern_returns_every_relationship(engine, living_room):
    result = engine.query(living_room, QueryRequest(pattern={}, top_k=1000))
    assert result.total_relationships == len(living_room.relationships)


def test_empty_graph_and_empty_text_are_handled(engine):
    empty = build_graph([], [], graph_id="empty")
    result = engine.query(empty, QueryRequest(text="everything on the shelf"))
    assert result.objects == [] and result.relationships == []
    with pytest.raises(QueryError) as info:
        engine.query(empty, QueryRequest(text="show me everything"))
    assert info.value.code == "query_empty"


def test_graph_over_the_configured_limit_is_a_typed_error(living_room):
    small = QueryEngine(QueryConfig(max_relationships_per_graph=3), embedder=TextEmbedder.shared())
    with pytest.raises(QueryError) as info:
        small.query(living_room, QueryRequest(text="couch"))
    assert info.value.code == "graph_too_large"


def test_parse_does_not_need_the_embedder():
    parsed = QueryEngine(embedder=None).parse(QueryRequest(text="chairs near the window"))
    assert (parsed.subject, parsed.predicate, parsed.object, parsed.mode) == (
        "chairs",
        "near",
        "window",
        "pattern",
    )


def test_a_known_category_does_not_answer_with_a_neighbouring_category(engine, living_room):
    """'sofa'~'chair' is 0.61: above the free-phrase threshold, below the known-category one."""
    result = engine.query(living_room, QueryRequest(text="sofa"))
    assert result.thresholds["label"] == QueryConfig().known_label_threshold
    assert _labels(result.objects) == ["sofa"]
    free = engine.query(living_room, QueryRequest(text="seat"))
    assert free.thresholds["label"] == QueryConfig().label_threshold
    assert _labels(free.objects)[0] == "chair"


def test_concurrent_queries_agree(engine, living_room):
    from concurrent.futures import ThreadPoolExecutor

    texts = ["everything on the shelf", "couch", "chairs near the window", "where is the kettle"] * 4
    expected = {t: engine.query(living_room, QueryRequest(text=t)).model_dump() for t in set(texts)}
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(
            pool.map(lambda t: engine.query(living_room, QueryRequest(text=t)).model_dump(), texts)
        )
    assert results == [expected[t] for t in texts]


def test_edited_graph_is_reindexed_after_forget(engine):
    graph = build_graph([("sofa", (0, 0, 0)), ("tv", (1, 0, 0))], [(0, "facing", 1)], graph_id="editable")
    assert [o.object.label for o in engine.query(graph, QueryRequest(text="couch")).objects] == ["sofa"]
    graph.objects[0].label = "lamp"
    engine.forget("editable")
    assert engine.query(graph, QueryRequest(text="couch")).objects == []
