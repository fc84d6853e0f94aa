"""Grounding a whole graph: true objects kept, invented ones dropped with their edges, warnings."""

from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.schemas.graph import Relationship, SceneObject
from graphwrit3r.schemas.options import DEFAULT_MIN_EVIDENCE

from .conftest import outdoor_blob


def _invented(room, start_id: int) -> list[SceneObject]:
    """Boxes of the room's size class put where the scan is empty (above the walls)."""
    top = max(o.center[2] + o.size[2] / 2 for o in room.graph.objects)
    return [
        SceneObject(id=start_id + k, label="sofa", center=(o.center[0], o.center[1], top + 1.0 + o.size[2]), size=o.size, yaw=o.yaw)
        for k, o in enumerate(o for o in room.graph.objects if o.label not in ("floor", "wall", "ceiling"))
    ]


def test_true_objects_are_kept_and_invented_ones_dropped(room):
    grounding = SceneGrounding.from_samples(room.point_cloud.xyz, min_evidence=DEFAULT_MIN_EVIDENCE)
    truth = [o for o in room.graph.objects if o.label != "ceiling"]  # a ceiling is scanned only sometimes
    invented = _invented(room, 1000)
    edges = list(room.graph.relationships) + [
        Relationship(subject=invented[0].id, predicate="standing on", object=truth[0].id),
        Relationship(subject=truth[-1].id, predicate="same as", object=truth[-2].id),
    ]
    kept, kept_edges = grounding.ground(truth + invented, edges)
    kept_ids = {o.id for o in kept}
    assert {o.id for o in truth} <= kept_ids
    assert not kept_ids & {o.id for o in invented}
    assert all(0.0 <= o.evidence <= 1.0 and set(o.evidence_detail) == {"points", "surface", "height", "interior"} for o in kept)
    assert all(r.subject in kept_ids and r.object in kept_ids for r in kept_edges)
    judged = [r for r in kept_edges if r.predicate != "same as"]
    assert all(r.consistency is not None for r in judged)
    assert sum(r.consistency >= 0.5 for r in judged) >= 0.95 * len(judged)
    assert next(r for r in kept_edges if r.predicate == "same as").consistency is None
    assert [w.code for w in grounding.warnings()] == []


def test_min_consistency_drops_edges_geometry_contradicts(room):
    grounding = SceneGrounding.from_samples(room.point_cloud.xyz, min_consistency=0.5)
    objects = list(room.graph.objects)
    floor, other = objects[0], objects[-1]
    wrong = Relationship(subject=floor.id, predicate="standing on", object=other.id)
    unjudged = Relationship(subject=floor.id, predicate="part of", object=other.id)
    kept, edges = grounding.ground(objects, [wrong, unjudged])
    assert len(kept) == len(objects)  # min_evidence None: nothing dropped
    assert [r.predicate for r in edges] == ["part of"]


def test_a_scan_that_is_no_room_is_said_so():
    blob = SceneGrounding.from_samples(outdoor_blob(), min_evidence=DEFAULT_MIN_EVIDENCE)
    invented = [
        SceneObject(id=k, label="wall", center=(4.0 + 3 * (k % 2), 4.0, 6.0 + k), size=(4.0, 0.1, 2.5), yaw=0.0)
        for k in range(4)
    ]
    kept, _ = blob.ground(invented, [])
    assert kept == []
    assert [w.code for w in blob.warnings()] == ["no_room_structure", "mostly_unsupported"]


def test_relation_only_mode_keeps_given_objects(room):
    grounding = SceneGrounding.from_samples(room.point_cloud.xyz, min_evidence=0.99, drop_objects=False)
    kept, _ = grounding.ground(_invented(room, 0), [])
    assert len(kept) == len(_invented(room, 0)) and all(o.evidence == 0.0 for o in kept)
