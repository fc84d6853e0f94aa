"""Room structure: a generated room has a floor and walls; one object or an outdoor blob does not."""

import numpy as np

from graphwrit3r.model.grounding.room import room_structure

from .conftest import outdoor_blob


def test_a_generated_room_is_a_room(room):
    structure = room_structure(room.point_cloud.xyz)
    floor_top = next(o for o in room.graph.objects if o.label == "floor")
    assert structure.is_room
    assert abs(structure.floor_z - (floor_top.center[2] + floor_top.size[2] / 2)) < 0.1
    assert structure.wall_length > 8.0


def test_one_object_is_not_a_room(room):
    sofa_like = max((o for o in room.graph.objects if o.label not in ("floor", "wall", "ceiling", "door", "window")),
                    key=lambda o: o.size[0] * o.size[1] * o.size[2])
    structure = room_structure(room.point_cloud.xyz[room.point_object_ids == sofa_like.id])
    assert not structure.is_room and not structure.walls


def test_an_outdoor_blob_is_not_a_room():
    structure = room_structure(outdoor_blob())
    assert not structure.walls and not structure.is_room


def test_a_room_without_its_walls_is_not_a_room(room):
    walls = {o.id for o in room.graph.objects if o.label in ("wall", "door", "window")}
    keep = ~np.isin(room.point_object_ids, list(walls))
    structure = room_structure(room.point_cloud.xyz[keep])
    assert structure.floor and not structure.is_room


def test_no_points_is_not_a_room():
    assert not room_structure(np.zeros((0, 3))).is_room
