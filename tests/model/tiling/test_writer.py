"""End to end with the tiny random model: a two-room scan is partitioned, decoded per room, merged."""

from __future__ import annotations

from dataclasses import replace

import pytest

from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.model.tiling.writer import TilingError, TilingLimits, check_floor_area, wants_partition
from graphwrit3r.schemas import GenerateOptions, SceneGraph

from .conftest import plan_cloud, two_rooms

# a random model writes objects when it samples (greedy, it closes the list at once)
OPTIONS = {"max_objects": 4, "max_relationships": 4, "max_new_tokens": 240, "grounding": "off", "partition": "rooms",
           "temperature": 1.5, "seed": 5, "labels": ["chair", "table", "wall"]}


def _cloud(xyz) -> PointCloud:
    return PointCloud(xyz=xyz, rgb=(xyz * 0 + 0.5).astype(xyz.dtype))


@pytest.fixture
def writer(tiny_writer):
    limits = tiny_writer.tiling
    yield tiny_writer
    tiny_writer.tiling = limits


def test_two_rooms_decode_into_one_graph_with_a_rooms_layer(writer):
    _, xyz = two_rooms()
    events = list(writer.stream(point_cloud=_cloud(xyz), options=OPTIONS))
    stages = [e.data for e in events if e.type == "stage"]
    assert stages[0] == {"stage": "partition"}
    assert {"stage": "decode", "rooms_done": 0, "rooms": 2} in stages
    graph = SceneGraph.model_validate(events[-1].data["graph"])
    assert events[-1].type == "graph"
    assert [r.label for r in graph.rooms] == ["room", "room"]
    ids = [o.id for o in graph.objects]
    assert ids == list(range(len(ids))) and ids
    assert sorted(i for r in graph.rooms for i in r.objects) == ids  # each object in exactly one room
    streamed = [e.data["object"]["id"] for e in events if e.type == "object"]
    assert streamed == ids  # the stream carries the merged objects
    assert {"partition", "regions", "merge"} <= set(graph.timings_ms)
    # the same scan as one room: no rooms layer, the old path
    plain = writer.generate(point_cloud=_cloud(xyz), options=OPTIONS | {"partition": "off"})
    assert plain.rooms == [] and "rooms" not in plain.model_dump(mode="json")


def test_batch_mixes_partitioned_and_plain_scans(writer):
    _, xyz = two_rooms()
    small = plan_cloud([(0, 0, 3, 3)])
    graphs = writer.generate_batch([
        {"point_cloud": _cloud(small), "options": OPTIONS | {"partition": "auto"}},
        {"point_cloud": _cloud(xyz), "options": OPTIONS},
    ])
    assert graphs[0].rooms == []
    assert len(graphs[1].rooms) == 2


def test_auto_partitions_only_scans_wider_than_the_room_window():
    _, xyz = two_rooms()  # 10 m wide
    request = {"point_cloud": _cloud(xyz)}
    auto = GenerateOptions(partition="auto")
    assert wants_partition(request, auto, TilingLimits(room_window_m=9.0))
    assert not wants_partition(request, auto, TilingLimits(room_window_m=14.0))
    assert not wants_partition(request, GenerateOptions(partition="off"), TilingLimits(room_window_m=1.0))


def test_limits_are_coded_errors(writer):
    _, xyz = two_rooms()
    writer.tiling = replace(TilingLimits(), max_regions=1)
    with pytest.raises(TilingError) as exc:
        writer.generate(point_cloud=_cloud(xyz), options=OPTIONS)
    assert exc.value.code == "too_many_regions" and exc.value.details["regions"] == 2
    with pytest.raises(TilingError) as exc:
        check_floor_area(_cloud(xyz), None, GenerateOptions(), TilingLimits(max_area_m2=30.0))
    assert exc.value.code == "floor_too_large"
    check_floor_area(_cloud(xyz), None, GenerateOptions(partition="off"), TilingLimits(max_area_m2=30.0))
