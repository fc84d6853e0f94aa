"""Grounding a whole graph: true objects kept, invented ones dropped with their edges, warnings."""

import numpy as np
import pytest

from graphwrit3r.model.grounding.room import room_structure
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.preprocess.scene import prepare_scene
from graphwrit3r.model.preprocess.upright import upright_scans
from graphwrit3r.model.synth import generate_scene, scene_seed
from graphwrit3r.schemas.graph import Relationship, SceneObject
from graphwrit3r.schemas.options import DEFAULT_MIN_EVIDENCE, DEFAULT_NON_ROOM_MIN_EVIDENCE

from .conftest import LIGHT, outdoor_blob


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


def _light_v3(**overrides):
    from graphwrit3r.model.synth import SynthConfig

    return SynthConfig.preset("v3", points_per_m2=150, min_points=8000, max_points=20000, make_gaussians=False, **overrides)


def _parts_of(piece: SceneObject, start_id: int) -> list[SceneObject]:
    """Boxes a room model writes on one object's own points: its halves, its lower part, the whole box, named as furniture."""
    cx, cy, cz = piece.center
    sx, sy, sz = piece.size
    boxes = [
        ((cx - sx / 4, cy, cz), (sx / 2, sy, sz)),
        ((cx + sx / 4, cy, cz), (sx / 2, sy, sz)),
        ((cx, cy, cz - sz / 4), (sx, sy, sz / 2)),
        ((cx, cy, cz), (sx, sy, sz)),
    ]
    return [SceneObject(id=start_id + k, label="cabinet", center=c, size=s, yaw=piece.yaw) for k, (c, s) in enumerate(boxes)]


def test_a_single_object_scan_holds_invented_furniture_to_the_stricter_bar():
    from graphwrit3r.model.synth.nonroom import single_object

    cloud, truth = single_object(0, config=_light_v3())  # a counter
    piece = truth.objects[0]
    shell = [SceneObject(id=50, label="wall", center=(piece.center[0], piece.center[1], 1.2), size=(3.0, 0.1, 2.4), yaw=0.0)]
    objects = _parts_of(piece, 10) + shell
    plain = SceneGrounding.from_samples(cloud.xyz, min_evidence=DEFAULT_MIN_EVIDENCE)
    evidence = {o.id: plain.measure(o).evidence for o in objects}
    bar = 0.5 * (DEFAULT_MIN_EVIDENCE + max(evidence[o.id] for o in objects[:-1]))  # between the weakest kept and the best
    strict = SceneGrounding.from_samples(cloud.xyz, min_evidence=DEFAULT_MIN_EVIDENCE, non_room_min_evidence=bar)
    kept, _ = strict.ground(objects, [])
    assert not strict.structure.is_room
    assert {o.id for o in kept} == {o.id for o in objects[:-1] if evidence[o.id] >= bar}
    assert {o.id for o in plain.ground(objects, [])[0]} == {o.id for o in objects[:-1] if evidence[o.id] >= DEFAULT_MIN_EVIDENCE}
    warning = next(w for w in strict.warnings() if w.code == "no_room_structure")
    between = sum(DEFAULT_MIN_EVIDENCE <= evidence[o.id] < bar for o in objects[:-1])
    assert between >= 1, "some invented part is as well supported as furniture in a room"
    expected = {"wall": 1, "cabinet": between}
    assert warning.dropped == expected  # the evidence-only drops are not the room rule's
    assert all(f"{n} {label}" in warning.message for label, n in expected.items())


def test_the_non_room_bar_leaves_rooms_alone(room):
    """The strictest bar changes nothing on a generated room (nor on a perturbed v3 one): their scans show a room."""
    from graphwrit3r.model.synth import generate_scene, scene_seed

    perturbed = generate_scene(scene_seed("test", 3), _light_v3(scan_artifact_strength=1.0))
    for scene in (room, perturbed):
        objects = list(scene.graph.objects) + _invented(scene, 1000)
        kept = {}
        for bar in (None, 1.0):
            grounding = SceneGrounding.from_samples(scene.point_cloud.xyz, min_evidence=DEFAULT_MIN_EVIDENCE, non_room_min_evidence=bar)
            kept[bar] = [o.id for o in grounding.ground(objects, [])[0]]
            assert grounding.warnings() == []
        assert kept[1.0] == kept[None] and len(kept[None]) >= len(scene.graph.objects) - 2


def test_a_floor_on_the_floor_plane_of_a_yard_is_kept_and_a_bed_cut_from_a_car_is_not():
    from graphwrit3r.model.synth.nonroom import paved_yard

    cloud, truth = paved_yard(1)
    floor = truth.objects[0].model_copy(update={"id": 1, "size": (8.0, 8.0, 0.05), "center": (6.0, 6.0, 0.02)})
    low = cloud.xyz[(cloud.xyz[:, 2] > 0.2) & (cloud.xyz[:, 2] < 1.3)]  # car sides and tree trunks, no paving, no crowns
    grid = np.arange(2.0, 10.01, 0.1)
    counts = [(int(np.sum((np.abs(low[:, 0] - x) < 2.1) & (np.abs(low[:, 1] - y) < 0.9))), x, y) for x in grid for y in grid]
    _, x, y = max(counts)  # the car is where a 4.2 m x 1.8 m box holds the most low samples
    bed = SceneObject(id=2, label="bed", center=(float(x), float(y), 0.6), size=(1.8, 2.1, 1.2), yaw=0.0)
    plain = SceneGrounding.from_samples(cloud.xyz, min_evidence=DEFAULT_MIN_EVIDENCE, non_room_min_evidence=None)
    assert [o.id for o in plain.ground([floor, bed], [])[0]] == [1, 2]
    assert 0.5 < plain.measure(bed).evidence < 0.9  # the car's top and sides support a bed-sized box well
    strict = SceneGrounding.from_samples(cloud.xyz, min_evidence=DEFAULT_MIN_EVIDENCE, non_room_min_evidence=0.9)
    assert strict.structure.floor and not strict.structure.walls
    assert [o.id for o in strict.ground([floor, bed], [])[0]] == [1]  # the paving is there: its floor stays
    assert next(w for w in strict.warnings() if w.code == "no_room_structure").dropped == {"bed": 1}


@pytest.mark.parametrize("index", [0, 2, 5])  # a counter, a kitchen cabinet, a nightstand
def test_the_default_non_room_bar_keeps_a_lone_piece_boxed_whole(index):
    """A correct box on a scan of one object is not invented: the default bar must let it through."""
    from graphwrit3r.model.synth.nonroom import single_object

    cloud, truth = single_object(index, config=_light_v3())
    grounding = SceneGrounding.from_samples(
        cloud.xyz, min_evidence=DEFAULT_MIN_EVIDENCE, non_room_min_evidence=DEFAULT_NON_ROOM_MIN_EVIDENCE
    )
    kept, _ = grounding.ground(truth.objects, [])
    assert not grounding.structure.is_room
    assert [o.id for o in kept] == [truth.objects[0].id]
    warning = next(w for w in grounding.warnings() if w.code == "no_room_structure")
    assert warning.dropped is None and "no object was dropped" in warning.message


def test_grounding_over_the_writers_voxels_takes_its_wall_direction_and_keeps_the_same_objects():
    """The room check reuses the direction the writer aligned the scan by; what it keeps is what measuring it again kept."""
    scene = generate_scene(scene_seed("test", 4), LIGHT)
    upright = upright_scans(scene.point_cloud, None)
    prepared = prepare_scene(upright.point_cloud, None, cell_size=0.05, max_voxels=100_000)
    prepared.wall_alignment = upright.wall_alignment
    settings = {"min_evidence": DEFAULT_MIN_EVIDENCE, "non_room_min_evidence": DEFAULT_NON_ROOM_MIN_EVIDENCE, "fit_boxes": True}
    reused = SceneGrounding.from_prepared(prepared, **settings)
    measured = SceneGrounding(reused.cells, **settings)
    assert reused.wall_yaw == upright.wall_alignment.angle != 0.0 and measured.wall_yaw is None
    assert reused.structure == room_structure(reused.cells.centers, upright.wall_alignment.angle)
    assert (reused.structure.floor, reused.structure.floor_z, reused.structure.walls) == (
        measured.structure.floor, measured.structure.floor_z, measured.structure.walls)
    decoded = list(scene.graph.objects) + _invented(scene, 1000)
    kept, _ = reused.ground(decoded, [])
    assert kept == measured.ground(decoded, [])[0]
    assert 0 < len(kept) < len(decoded)
