"""Non-room scans: each is judged no room by grounding's own room test, and carries its truth."""

from __future__ import annotations

import numpy as np
import pytest

from graphwrit3r.model.grounding.room import room_structure
from graphwrit3r.model.synth import SynthConfig
from graphwrit3r.model.synth.nonroom import ROOM_SHELL, outdoor_blob, paved_yard, single_object

LIGHT_V3 = SynthConfig.preset("v3", points_per_m2=150, min_points=8000, max_points=20000, make_gaussians=False)


@pytest.mark.parametrize("with_floor", [False, True])
def test_one_piece_of_furniture_alone(with_floor):
    cloud, truth = single_object(0, with_floor=with_floor, config=LIGHT_V3)
    piece = truth.objects[0]
    assert piece.label not in ROOM_SHELL
    assert [o.label for o in truth.objects[1:]] == (["floor"] if with_floor else [])
    c, s = np.cos(piece.yaw), np.sin(piece.yaw)
    d = cloud.xyz - np.asarray(piece.center)
    local = np.c_[c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]]  # in the piece's own frame
    inside = np.all(np.abs(local) <= np.asarray(piece.size) / 2 + 0.05, axis=1)
    if with_floor:
        floor = truth.objects[1]
        assert floor.size[0] <= max(piece.size[:2]) + 1.05 and floor.size[1] <= max(piece.size[:2]) + 1.05
        assert inside.mean() < 1.0  # the floor patch reaches beyond the piece
    else:
        assert inside.all()
    structure = room_structure(cloud.xyz)
    assert not structure.walls and not structure.is_room


def test_pieces_cycle_through_the_largest():
    labels = {single_object(i, config=LIGHT_V3)[1].objects[0].label for i in range(3)}
    assert len(labels) >= 2


@pytest.mark.parametrize("seed", [0, 1])
def test_outdoor_ground_has_no_walls(seed):
    structure = room_structure(outdoor_blob(seed).xyz)  # its gentle slope may read as a floor plane
    assert not structure.walls and not structure.is_room


def test_a_paved_yard_has_a_floor_plane_but_no_walls():
    cloud, truth = paved_yard(0)
    structure = room_structure(cloud.xyz)
    assert structure.floor and not structure.walls and not structure.is_room
    assert abs(structure.floor_z) < 0.1
    assert [o.label for o in truth.objects] == ["floor"]


def test_same_seed_same_scan():
    a, b = paved_yard(3)[0], paved_yard(3)[0]
    assert np.array_equal(a.xyz, b.xyz) and not np.array_equal(a.xyz, paved_yard(4)[0].xyz)
