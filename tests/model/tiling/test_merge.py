"""Merging region graphs: unique ids, duplicates fused, foreign copies dropped, cross-region edges, rooms."""

from __future__ import annotations

from graphwrit3r.model.tiling import partition_floor
from graphwrit3r.model.tiling.merge import merge_regions
from graphwrit3r.schemas.graph import Relationship, SceneGraph, SceneObject

from .conftest import two_rooms


def _obj(i, label, center, size, yaw=0.0):
    return SceneObject(id=i, label=label, center=center, size=size, yaw=yaw)


def _partition():
    _, xyz = two_rooms()
    part = partition_floor(xyz)
    left = 0 if part.regions[0].polygon[:, 0].mean() < part.regions[1].polygon[:, 0].mean() else 1
    return part, left, 1 - left


def test_merge_fuses_the_shared_wall_drops_foreign_copies_and_relates_across():
    part, left, right = _partition()
    wall = ((5.0, 2.0, 1.3), (4.0, 0.1, 2.6), 1.5707963)
    graphs = [SceneGraph(), SceneGraph()]
    graphs[left] = SceneGraph(
        objects=[_obj(0, "floor", (2.5, 2.0, 0.0), (5.0, 4.0, 0.02)), _obj(1, "chair", (2.0, 2.0, 0.45), (0.5, 0.5, 0.9)),
                 _obj(2, "wall", *wall), _obj(3, "table", (4.3, 1.0, 0.4), (0.8, 0.8, 0.8))],
        relationships=[Relationship(subject=1, predicate="standing on", object=0),
                       Relationship(subject=3, predicate="standing on", object=0)],
    )
    graphs[right] = SceneGraph(
        objects=[_obj(0, "floor", (7.5, 2.0, 0.0), (5.0, 4.0, 0.02)),
                 _obj(1, "wall", (5.02, 2.0, 1.3), (4.0, 0.12, 2.6), 1.5707963),  # the same wall, seen from the right
                 _obj(2, "chair", (2.1, 2.0, 0.45), (0.5, 0.5, 0.9)),  # a partial view of the left room's chair
                 _obj(3, "door", (5.0, 1.95, 1.0), (0.9, 0.12, 2.0), 1.5707963),
                 _obj(4, "cabinet", (5.45, 1.0, 0.4), (0.6, 0.5, 0.8))],
        relationships=[Relationship(subject=4, predicate="standing on", object=0),
                       Relationship(subject=2, predicate="standing on", object=0),  # its end is dropped
                       Relationship(subject=3, predicate="attached to", object=1)],
    )
    merged = merge_regions(part, graphs, merge_iou=0.25, predicates=None)
    graph = SceneGraph(objects=merged.objects, relationships=merged.relationships, rooms=merged.rooms)  # validates
    ids = [o.id for o in graph.objects]
    assert ids == list(range(len(ids)))
    labels = sorted(o.label for o in graph.objects)
    assert labels == ["cabinet", "chair", "door", "floor", "floor", "table", "wall"]
    assert merged.dropped_foreign == 1 and merged.fused == 1
    by_label = {o.label: o.id for o in graph.objects if o.label != "floor"}
    edges = {(r.subject, r.predicate, r.object) for r in graph.relationships}
    # the right room's door keeps its edge to the wall, which was fused into the left room's copy
    assert (by_label["door"], "attached to", by_label["wall"]) in edges
    # table (left) and cabinet (right) stand 0.45 m apart across the wall: a cross-region pass edge
    close = {(by_label["table"], "close by", by_label["cabinet"]), (by_label["cabinet"], "close by", by_label["table"])}
    assert len(close & edges) == 1
    rooms = {r.id: set(r.objects) for r in graph.rooms}
    assert by_label["chair"] in rooms[part.regions[left].id]
    assert by_label["cabinet"] in rooms[part.regions[right].id]
    assert set().union(*rooms.values()) == set(ids)  # every object in exactly one room
    assert sum(len(v) for v in rooms.values()) == len(ids)


def test_cross_region_pass_respects_the_allowed_predicates():
    part, left, right = _partition()
    graphs = [SceneGraph(), SceneGraph()]
    graphs[left] = SceneGraph(objects=[_obj(0, "wall", (5.0, 2.0, 1.3), (4.0, 0.1, 2.6), 1.5707963)])
    graphs[right] = SceneGraph(objects=[_obj(0, "door", (5.0, 1.95, 1.0), (0.9, 0.12, 2.0), 1.5707963)])
    with_edge = merge_regions(part, graphs, predicates=None)
    assert [(r.predicate) for r in with_edge.relationships] == ["attached to"]
    assert with_edge.cross_edges == 1
    without = merge_regions(part, graphs, predicates=["standing on"])
    assert without.relationships == []


def test_merge_needs_one_graph_per_region():
    part, _, _ = _partition()
    try:
        merge_regions(part, [SceneGraph()])
    except ValueError as exc:
        assert "regions" in str(exc)
    else:
        raise AssertionError("expected a ValueError")
