"""Grounding inside ``GraphWriter``: scores streamed with each element, objects dropped, warnings, off switch."""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.schemas import GenerateOptions, GivenObject, SceneGraph

from .conftest import random_room

LIMITS = {"temperature": 1.0, "max_objects": 8, "max_relationships": 6, "max_new_tokens": 400}


def _run(writer, cloud, **options):
    events = list(writer.stream(point_cloud=cloud, options=GenerateOptions(**LIMITS, **options)))
    return events, SceneGraph.model_validate(events[-1].data["graph"])


def test_every_element_carries_its_scores_in_the_stream_and_the_graph(tiny_writer):
    seen_objects = 0
    for seed in range(4):
        events, graph = _run(tiny_writer, random_room(seed, n=400), seed=seed, min_evidence=None)
        streamed = [e.data["object"] for e in events if e.type == "object"]
        assert streamed == [o.model_dump(mode="json") for o in graph.objects]
        for obj in graph.objects:
            assert 0.0 <= obj.evidence <= 1.0
            measures = {"points", "surface", "height", "interior"}
            assert measures <= set(obj.evidence_detail) <= measures | {"box_fit"}  # box_fit: furniture, fit on
        for rel in graph.relationships:
            assert rel.consistency is None or 0.0 <= rel.consistency <= 1.0
        assert graph.timings_ms["ground"] >= 0.0
        seen_objects += len(graph.objects)
    assert seen_objects > 0


def test_the_default_drops_what_the_scan_does_not_support(tiny_writer):
    kept_total = dropped_total = 0
    for seed in range(4):
        cloud = random_room(seed, n=400)
        _, everything = _run(tiny_writer, cloud, seed=seed, min_evidence=None, relation_pass="joint")
        events, filtered = _run(tiny_writer, cloud, seed=seed, relation_pass="joint")
        threshold = GenerateOptions().min_evidence
        expected = [o for o in everything.objects if o.evidence >= threshold]
        assert filtered.objects == expected
        assert [e.data["object"]["id"] for e in events if e.type == "object"] == [o.id for o in expected]
        ids = {o.id for o in filtered.objects}
        assert all(r.subject in ids and r.object in ids for r in filtered.relationships)
        kept_total += len(expected)
        dropped_total += len(everything.objects) - len(expected)
    assert dropped_total > 0, "a random model writes boxes in empty space"


def test_grounding_off_scores_nothing_and_drops_nothing(tiny_writer):
    cloud = random_room(1, n=400)
    _, off = _run(tiny_writer, cloud, seed=1, grounding="off")
    _, kept = _run(tiny_writer, cloud, seed=1, min_evidence=None)
    assert [o.id for o in off.objects] == [o.id for o in kept.objects]
    assert all(o.evidence is None and o.evidence_detail is None for o in off.objects)
    assert all(r.consistency is None for r in off.relationships)
    assert off.warnings == [] and "ground" not in off.timings_ms


def test_given_objects_are_scored_not_dropped(tiny_writer):
    given = [GivenObject(id=5, label="chair", center=(40.0, 40.0, 5.0), size=(0.5, 0.5, 0.9)),
             GivenObject(id=6, label="floor", center=(2.0, 2.0, 0.0), size=(4, 4, 0.05))]
    graph = tiny_writer.generate(point_cloud=random_room(2, n=400), options={"objects": [g.model_dump() for g in given],
                                                                            "max_relationships": 2, "max_new_tokens": 100})
    assert [o.id for o in graph.objects] == [5, 6]
    assert graph.objects[0].evidence == 0.0


def test_a_scan_that_is_no_room_gets_a_warning(tiny_writer):
    rng = np.random.default_rng(0)
    blob = (rng.standard_normal((3000, 3)) * 0.4 + 1.0).astype(np.float32)
    graph = tiny_writer.generate(point_cloud=PointCloud(xyz=blob, rgb=rng.random((3000, 3), dtype=np.float32)),
                                 options=GenerateOptions(**LIMITS, seed=0))
    assert "no_room_structure" in [w.code for w in graph.warnings]


def test_relation_only_stream_and_graph_agree_on_consistency(tiny_writer):
    given = [GivenObject(id=1, label="chair", center=(1.0, 1.0, 0.45), size=(0.5, 0.5, 0.9)),
             GivenObject(id=2, label="floor", center=(2.0, 2.0, 0.0), size=(4, 4, 0.05))]
    for seed in range(3):
        options = {"objects": [g.model_dump() for g in given], "max_relationships": 3, "max_new_tokens": 120,
                   "temperature": 1.0, "seed": seed}
        events = list(tiny_writer.stream(point_cloud=random_room(2, n=400), options=options))
        graph = SceneGraph.model_validate(events[-1].data["graph"])
        streamed = [e.data["relationship"] for e in events if e.type == "relationship"]
        assert streamed == [r.model_dump(mode="json") for r in graph.relationships]


def test_box_fit_scan_marks_every_furniture_box_and_the_stream_and_the_graph_agree(tiny_writer):
    marked = 0  # a random model's boxes rarely hold enough samples to be refitted (bench_box_fit checks that on real rooms)
    for seed in range(4):
        cloud = random_room(seed, n=400)
        _, off = _run(tiny_writer, cloud, seed=seed, min_evidence=None, box_fit="off")
        events, fitted = _run(tiny_writer, cloud, seed=seed, min_evidence=None, box_fit="scan")
        assert [e.data["object"] for e in events if e.type == "object"] == [o.model_dump(mode="json") for o in fitted.objects]
        assert [(o.id, o.label, o.yaw, o.evidence) for o in fitted.objects] == [(o.id, o.label, o.yaw, o.evidence) for o in off.objects]
        for before, after in zip(off.objects, fitted.objects, strict=True):
            flag = after.evidence_detail.get("box_fit")
            assert flag in (0.0, 1.0) if before.label not in ("wall", "floor", "ceiling", "door", "window") else flag is None
            if flag == 0.0 or flag is None:
                assert (after.center, after.size) == (before.center, before.size)
            marked += flag is not None
        assert all("box_fit" not in o.evidence_detail for o in off.objects)
    assert marked > 0
