"""Room structure: a generated room has a floor and walls; one object or an outdoor blob does not."""

import numpy as np
import pytest

from graphwrit3r.model.grounding.room import room_structure
from graphwrit3r.model.preprocess.wall_alignment import estimate_wall_yaw, scan_wall_alignment
from graphwrit3r.model.synth import generate_scene, scene_seed

from .conftest import LIGHT, outdoor_blob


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


@pytest.mark.parametrize("index", [2, 4, 5, 8])  # rooms the generator turned off the axes
def test_the_walls_direction_the_writer_measured_gives_the_structure_measured_on_the_cells(index):
    """Grounding takes the writer's wall direction instead of measuring it again on the cells."""
    cloud = generate_scene(scene_seed("test", index), LIGHT).point_cloud
    alignment = scan_wall_alignment(cloud, None)
    assert abs(alignment.angle) > 0.01  # turned: the given direction matters
    cells = np.unique(np.floor(cloud.xyz / 0.025), axis=0) * 0.025 + 0.0125
    measured, given = room_structure(cells), room_structure(cells, alignment.angle)
    assert measured.is_room
    assert (given.floor, given.floor_z, given.walls) == (measured.floor, measured.floor_z, measured.walls)
    assert given.wall_length == pytest.approx(measured.wall_length, rel=0.1)


def test_a_given_walls_direction_is_used_not_measured(room):
    """Turned half a quarter off, the plan's walls no longer fall into thin straight columns."""
    cells = room.point_cloud.xyz
    right = estimate_wall_yaw(cells)
    assert room_structure(cells, right).walls
    assert room_structure(cells, right + np.pi / 8).wall_length < room_structure(cells, right).wall_length / 2
