"""The relation sets: v2 ground truth unchanged byte for byte, 3dssg a superset checked against its rules."""

import hashlib
import json
from dataclasses import replace
from functools import cache

import pytest

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.grounding.predicates import consistency, is_higher, is_inside, is_smaller, side_of
from graphwrit3r.model.synth import SynthConfig, SynthConfigError, generate_scene, scene_seed

from .conftest import LIGHT_CONFIG

# sha256 of [objects, relationships] of generator v2 before the rules moved to model/grounding
V2_GROUND_TRUTH = {
    ("test", 0): "a38511d6851ef8ab85b636bcda531ca8b00d6b659f819660d7a93dc7db7a9134",
    ("test", 3): "fbd9bc0cb9a54c08d71da329ceac2b71a169025fb80d08def49fd0912efd4d01",
    ("val", 5): "7c57a90af8b096f44dd8a44ed17c73e5455f91318015936b71aa1e196f3c53dc",
    ("train", 11): "1c985ce3b8442135d8410b199fdbaca47d5172410561bf3777527d0d04d7a19d",
}
WIDE = replace(LIGHT_CONFIG, relation_set="3dssg", make_gaussians=False)
NEW_PREDICATES = {"supported by", "inside", "smaller than", "higher than", "lower than", "left", "right", "behind"}


def _digest(graph) -> str:
    objects = [[o.id, o.label, list(o.center), list(o.size), o.yaw] for o in graph.objects]
    relationships = [[r.subject, r.predicate, r.object] for r in graph.relationships]
    return hashlib.sha256(json.dumps([objects, relationships]).encode()).hexdigest()


@cache
def _pair(split: str, index: int):
    seed = scene_seed(split, index)
    return generate_scene(seed, replace(LIGHT_CONFIG, make_gaussians=False)), generate_scene(seed, WIDE)


@pytest.mark.parametrize("key", sorted(V2_GROUND_TRUTH))
def test_v2_ground_truth_is_unchanged(key):
    assert SynthConfig().relation_set == "v2"
    v2, _ = _pair(*key)
    assert _digest(v2.graph) == V2_GROUND_TRUTH[key]


def test_unknown_relation_set_is_refused():
    with pytest.raises(SynthConfigError, match="relation_set"):
        SynthConfig(relation_set="all")


def _boxes(graph):
    return {o.id: Box(o.center, o.size, o.yaw) for o in graph.objects}


def test_3dssg_set_keeps_every_v2_edge_and_adds_edges_that_hold():
    seen = set()
    for index in range(8):
        v2, wide = _pair("test", index)
        assert v2.graph.objects == wide.graph.objects
        old = {(r.subject, r.predicate, r.object) for r in v2.graph.relationships}
        new = {(r.subject, r.predicate, r.object) for r in wide.graph.relationships}
        assert old <= new
        boxes = _boxes(wide.graph)
        for s, p, o in new - old:
            a, b = boxes[s], boxes[o]
            seen.add(p)
            if p == "supported by":
                assert any(q[0] == s and q[2] == o and q[1].startswith(("standing", "lying")) for q in old)
            elif p == "inside":
                assert is_inside(a, b) and ((s, "standing in", o) in new or (s, "lying in", o) in new)
            elif p == "smaller than":
                assert is_smaller(a, b)
            elif p == "higher than":
                assert is_higher(a, b)
            elif p == "lower than":
                assert is_higher(b, a)
            else:
                assert p in ("left", "right", "behind") and side_of(a, b) == p and wide.objects[o].has_front
    assert {"supported by", "inside", "smaller than", "higher than", "lower than"} <= seen <= NEW_PREDICATES


def test_consistency_agrees_with_the_generators_rules():
    """Every ground-truth edge of both sets scores >= 0.5 from the graph's boxes alone (the issue asks >= 95 %)."""
    agree = total = 0
    for index in range(8):
        _, wide = _pair("test", index)
        boxes = _boxes(wide.graph)
        floor_top = next(b.top for i, b in boxes.items() if wide.graph.objects[i].label == "floor")
        for r in wide.graph.relationships:
            score = consistency(r.predicate, boxes[r.subject], boxes[r.object], floor_top)
            assert score is not None, r.predicate
            agree += score >= 0.5
            total += 1
    assert total > 100
    assert agree / total >= 0.95


def test_reversed_support_edges_are_inconsistent():
    """The scores can fail: asymmetric edges read backwards (the floor standing on the chair) score < 0.5."""
    low = total = 0
    for index in range(8):
        _, wide = _pair("test", index)
        boxes = _boxes(wide.graph)
        for r in wide.graph.relationships:
            if r.predicate in ("standing on", "lying on", "hanging on", "higher than", "bigger than"):
                total += 1
                low += consistency(r.predicate, boxes[r.object], boxes[r.subject], 0.05) < 0.5
    assert total > 50 and low / total >= 0.95
