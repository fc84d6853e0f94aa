"""Merging repeated detections: which objects go, where their relationships move."""

from __future__ import annotations

from graphwrit3r.model.generation.merging import DuplicateMerger, merge_duplicates
from graphwrit3r.schemas.graph import Relationship, SceneObject


def _obj(i: int, label: str, x: float, size: float = 1.0, yaw: float = 0.0) -> SceneObject:
    return SceneObject(id=i, label=label, center=(x, 0.0, 0.5), size=(size, size, 1.0), yaw=yaw)


def _rel(s: int, p: str, o: int) -> Relationship:
    return Relationship(subject=s, predicate=p, object=o)


def test_a_same_label_repeat_is_merged_and_its_edges_move():
    objects = [
        _obj(0, "desk", 0.0),
        _obj(1, "chair", 0.1),  # overlaps the desk, other label: kept
        _obj(2, "desk", 0.2),  # IoU with desk 0 = 0.8 / 1.2 = 0.667: merged into 0
        _obj(3, "desk", 3.0),  # far away: kept
        _obj(4, "floor", 0.0, size=10.0),
    ]
    rels = [
        _rel(1, "close by", 0),
        _rel(1, "close by", 2),  # becomes a repeat of the edge above: dropped
        _rel(2, "standing on", 4),  # moves to desk 0
        _rel(2, "close by", 0),  # becomes a self-loop: dropped
        _rel(3, "bigger than", 2),  # moves to desk 0
    ]
    kept, edges = merge_duplicates(objects, rels, 0.25)
    assert [o.id for o in kept] == [0, 1, 3, 4]
    assert [(r.subject, r.predicate, r.object) for r in edges] == [
        (1, "close by", 0),
        (0, "standing on", 4),
        (3, "bigger than", 0),
    ]


def test_the_threshold_is_strict_and_rotation_counts():
    # Two unit boxes 0.5 apart overlap 0.5 / 1.5 = 1/3.
    pair = [_obj(0, "chair", 0.0), _obj(1, "chair", 0.5)]
    assert len(merge_duplicates(pair, [], 0.34)[0]) == 2
    assert len(merge_duplicates(pair, [], 0.33)[0]) == 1
    # A 45-degree turn shrinks the overlap of two long thin boxes far below an axis-aligned estimate.
    beam = SceneObject(id=0, label="shelf", center=(0, 0, 0.5), size=(2.0, 0.2, 1.0), yaw=0.0)
    turned = SceneObject(id=1, label="shelf", center=(0, 0, 0.5), size=(2.0, 0.2, 1.0), yaw=0.785398)
    assert len(merge_duplicates([beam, turned], [], 0.25)[0]) == 2


def test_none_keeps_every_object_but_still_drops_repeated_edges():
    objects = [_obj(0, "desk", 0.0), _obj(1, "desk", 0.0)]
    rels = [_rel(0, "close by", 1), _rel(0, "close by", 1), _rel(1, "close by", 0)]
    kept, edges = merge_duplicates(objects, rels, None)
    assert [o.id for o in kept] == [0, 1]
    assert [(r.subject, r.object) for r in edges] == [(0, 1), (1, 0)]


def test_an_object_merges_into_the_first_kept_copy_not_into_a_merged_one():
    merger = DuplicateMerger(0.25)
    assert merger.add(_obj(0, "book", 0.0))
    assert not merger.add(_obj(1, "book", 0.3))  # IoU 0.7 / 1.3 with book 0
    assert merger.add(_obj(2, "book", 0.9))  # IoU 0.1 / 1.9 with book 0; book 1 was not kept
    assert merger.merged == {1: 0}
    assert merger.relationship(_rel(1, "close by", 2)) == _rel(0, "close by", 2)
