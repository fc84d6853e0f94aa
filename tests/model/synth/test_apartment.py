"""Generated apartments: room count, ground truth consistent with the scan, door openings, the CLI."""

from __future__ import annotations

import json
from functools import cache

import numpy as np
import pytest

from graphwrit3r.cli import main
from graphwrit3r.model.evaluation.rooms import inside_polygon, polygon_iou
from graphwrit3r.model.synth import SynthConfig, SynthConfigError
from graphwrit3r.model.synth.apartment import DOOR_HEIGHT_M, generate_apartment
from graphwrit3r.schemas import SceneGraph

LIGHT_V3 = SynthConfig.preset("v3", points_per_m2=80, min_points=3000, max_points=9000,
                              splats_per_m2=80, min_splats=3000, max_splats=9000)
STRUCTURE = {"wall", "floor", "ceiling"}


@cache
def apartment(rooms: int = 3):
    return generate_apartment(11, rooms=rooms, config=LIGHT_V3)


def test_rooms_count_and_ids():
    apt = apartment()
    graph = apt.graph
    assert len(graph.rooms) == 4  # three rooms and the corridor
    assert [r.label for r in graph.rooms][-1] == "corridor"
    members = [i for r in graph.rooms for i in r.objects]
    assert sorted(members) == [o.id for o in graph.objects] == list(range(len(graph.objects)))
    assert len(graph.objects) == sum(len(s.graph.objects) for s in apt.rooms) + len(graph.rooms[-1].objects)
    assert len(graph.relationships) == sum(len(s.graph.relationships) for s in apt.rooms)
    SceneGraph.model_validate(graph.model_dump(mode="json"))


def test_objects_lie_in_their_room_and_rooms_do_not_overlap():
    graph = apartment().graph
    by_id = graph.object_by_id()
    for room in graph.rooms[:-1]:
        centres = np.array([by_id[i].center[:2] for i in room.objects if by_id[i].label not in STRUCTURE])
        poly = np.asarray(room.polygon)
        lo, hi = poly.min(axis=0) - 0.1, poly.max(axis=0) + 0.1  # doors, windows, pictures sit in or on the walls
        assert ((centres >= lo) & (centres <= hi)).all()
    for a in range(len(graph.rooms)):
        for b in range(a + 1, len(graph.rooms)):
            assert polygon_iou(graph.rooms[a].polygon, graph.rooms[b].polygon) < 0.01


def test_scan_samples_follow_the_rooms_and_doors_are_open():
    apt = apartment()
    xyz = apt.point_cloud.xyz
    assert len(apt.point_room_ids) == len(xyz)
    for k, room in enumerate(apt.graph.rooms):
        poly = np.asarray(room.polygon)
        mine = xyz[apt.point_room_ids == k]
        floor = mine[mine[:, 2] < 0.1]
        assert inside_polygon(floor[:, :2], poly).mean() > 0.95
    # each room's corridor-side wall has an opening: a strip along the corridor with no samples below door height
    corridor = np.asarray(apt.graph.rooms[-1].polygon)
    y_lo, y_hi = corridor[:, 1].min(), corridor[:, 1].max()
    for room in apt.graph.rooms[:-1]:
        poly = np.asarray(room.polygon)
        x0, x1 = poly[:, 0].min(), poly[:, 0].max()
        wall_y = y_lo - 0.05 if poly[:, 1].max() <= y_lo + 1e-3 else y_hi + 0.05
        near = xyz[(np.abs(xyz[:, 1] - wall_y) < 0.06) & (xyz[:, 0] > x0) & (xyz[:, 0] < x1)
                   & (xyz[:, 2] > 0.3) & (xyz[:, 2] < DOOR_HEIGHT_M - 0.1)]
        counts, _ = np.histogram(near[:, 0], bins=np.arange(x0, x1, 0.1))
        assert (counts == 0).sum() >= 6  # at least 0.6 m of the 0.9 m opening is clear


def test_deterministic_and_bounded():
    a = generate_apartment(5, rooms=2, config=LIGHT_V3)
    b = generate_apartment(5, rooms=2, config=LIGHT_V3)
    assert a.graph == b.graph
    assert np.array_equal(a.point_cloud.xyz, b.point_cloud.xyz)
    with pytest.raises(SynthConfigError):
        generate_apartment(5, rooms=9, config=LIGHT_V3)


def test_cli_writes_an_apartment(tmp_path):
    assert main(["synth", "--split", "test", "--count", "1", "--layout", "apartment", "--rooms", "2",
                 "--out", str(tmp_path), "--quiet"]) == 0
    graphs = list(tmp_path.glob("*.graph.json"))
    assert len(graphs) == 1 and len(list(tmp_path.glob("*.ply"))) == 2
    graph = SceneGraph.model_validate(json.loads(graphs[0].read_text()))
    assert len(graph.rooms) == 3 and graph.model.version == "3"
    assert main(["synth", "--split", "test", "--count", "1", "--layout", "apartment", "--rooms", "1",
                 "--out", str(tmp_path), "--quiet"]) != 0
