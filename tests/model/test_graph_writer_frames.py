"""The writer's up_axis (graphs of turned scans in the gravity frame, with the way back recorded) and its
runaway-repeat guard (the objects section ends once the decoder only repeats itself)."""

from __future__ import annotations

import json

import numpy as np

from graphwrit3r.model.evaluation.robustness.conditions import Y_DOWN_FILE
from graphwrit3r.model.generation.merging import DuplicateMerger
from graphwrit3r.model.preprocess.rigid import RigidTransform
from graphwrit3r.schemas import GenerateOptions, SceneGraph, SceneObject

from .conftest import random_room


def _final(writer, **kwargs) -> tuple[list, dict]:
    events = list(writer.stream(**kwargs))
    return events, events[-1].data


def test_a_scan_turned_by_up_axis_records_the_way_back(tiny_writer):
    cloud = random_room(0, n=600)
    file_cloud = RigidTransform(Y_DOWN_FILE).point_cloud(cloud)
    options = {"up_axis": "-y", "temperature": 1.0, "seed": 1, "max_new_tokens": 200}
    events, data = _final(tiny_writer, point_cloud=file_cloud, options=options)
    graph = SceneGraph.model_validate(data["graph"])
    assert np.allclose(np.array(graph.frame.to_input)[:3, :3], Y_DOWN_FILE)
    # the model saw the room z-up, so it decodes exactly what it decodes from the z-up room
    _, same = _final(tiny_writer, point_cloud=cloud, options=options | {"up_axis": "z"})
    assert data["text"] == same["text"]
    assert "to_input" not in same["graph"].model_dump(mode="json")["frame"]  # a graph in the scan's own frame serialises as before
    streamed = [e.data["object"] for e in events if e.type == "object"]
    assert [o["center"] for o in streamed] == [list(o.center) for o in graph.objects]


def test_prepare_levels_the_scan_before_wall_alignment(tiny_writer):
    cloud = random_room(3, n=600)
    prepared = tiny_writer.prepare(RigidTransform(Y_DOWN_FILE).point_cloud(cloud), None, up_axis="-y")
    assert np.allclose(prepared.gravity.rotation, Y_DOWN_FILE.T)
    assert tiny_writer.prepare(cloud, None).gravity.is_identity


def test_runaway_counts_repeats_in_a_row_and_resets_on_a_new_object():
    merger = DuplicateMerger(0.25)

    def chair(i: int, x: float) -> SceneObject:
        return SceneObject(id=i, label="chair", center=(x, 0.0, 0.4), size=(0.5, 0.5, 0.8), yaw=0.0)

    assert merger.add(chair(0, 0.0)) and not merger.runaway(2)
    assert not merger.add(chair(1, 0.01)) and not merger.runaway(2)
    assert not merger.add(chair(2, 0.02)) and merger.runaway(2) and not merger.runaway(3)
    assert merger.add(chair(3, 3.0)) and not merger.runaway(1)  # a new object: the decoder is finding things again
    assert not merger.runaway(None)
    assert not DuplicateMerger(None).runaway(1)


def test_a_tripped_guard_closes_the_objects_list(tiny_writer, monkeypatch):
    options = GenerateOptions(labels=["chair"], merge_iou=0.0, temperature=1.0, seed=0, max_objects=30, max_relationships=0)
    free = [len(_objects_written(tiny_writer, seed, options)) for seed in range(3)]
    assert max(free) >= 1  # the model writes objects when left alone...
    monkeypatch.setattr(DuplicateMerger, "runaway", lambda self, max_repeats: True)
    for seed in range(3):
        assert _objects_written(tiny_writer, seed, options) == []  # ...and none once the guard says it loops


def _objects_written(writer, seed: int, options: GenerateOptions) -> list:
    _, data = _final(writer, point_cloud=random_room(seed, n=300), options=options)
    return json.loads(data["text"].split("\n")[0])["objects"]
