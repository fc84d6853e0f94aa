"""The checkpoint bundled in the package: present, small, offline, and it writes a scene graph."""

from __future__ import annotations

import math

import numpy as np

from graphwrit3r.model import GraphWriter
from graphwrit3r.model.checkpoint.store import default_model_dir
from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import iou_matrix
from graphwrit3r.model.preprocess.wall_alignment import wrap_quarter_turn
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas import GenerateOptions, SceneGraph

MAX_BUNDLE_BYTES = 40 * 1024 * 1024


def test_bundled_checkpoint_is_complete_and_small():
    directory = default_model_dir()
    for name in ("config.json", "model.safetensors", "tokenizer.json", "tokenizer_config.json", "generation_config.json"):
        assert (directory / name).is_file(), name
    assert sum(p.stat().st_size for p in directory.iterdir()) < MAX_BUNDLE_BYTES


def test_bundled_model_writes_a_graph_for_a_held_out_room():
    writer = GraphWriter.from_pretrained(device="cpu")
    assert writer.info.name == "graphwrit3r-default"
    scene = generate_scene(scene_seed("test", 0), SynthConfig(make_gaussians=False))
    graph = writer.generate(point_cloud=scene.point_cloud, options={"max_objects": 40, "max_new_tokens": 1500})
    assert graph.objects, "the trained model finds objects in a held-out synthetic room"
    assert {"floor", "wall"} & {o.label for o in graph.objects}


def test_bundled_model_reads_the_scan(tmp_path):
    """Held-out loss with each room's own scan beats the loss with another room's scan.

    The first bundled checkpoint failed this (1.007 vs 1.031): its point tokens had collapsed to
    one vector, so it wrote the same average room for every input.
    """
    from graphwrit3r.model.training import TrainConfig, Trainer

    trainer = Trainer(TrainConfig(
        out_dir=str(tmp_path / "run"), init_from=str(default_model_dir()), eval_scenes=4, eval_decode_scenes=0,
        max_input_voxels=6000, synth={"max_points": 30000, "max_splats": 30000},
    ))
    metrics = trainer.evaluate()
    assert metrics["val_loss_swapped"] > 1.05 * metrics["val_loss"]
    assert metrics["val_token_spread"] > 0.1


def test_bundled_model_repeats_are_merged_alike_in_stream_and_graph():
    """merge_iou=0 merges every same-label overlap, which a trained model's output always has (walls meet at corners)."""
    writer = GraphWriter.from_pretrained(device="cpu")
    cloud = generate_scene(scene_seed("test", 1), SynthConfig(make_gaussians=False)).point_cloud
    # merging alone: grounding keeps every object, and no box is fitted (a fit reads the other objects kept)
    limits = {"max_objects": 40, "max_new_tokens": 1500, "min_evidence": None, "box_fit": "off"}
    raw = writer.generate(point_cloud=cloud, options=GenerateOptions(merge_iou=None, **limits))
    events = list(writer.stream(point_cloud=cloud, options=GenerateOptions(merge_iou=0.0, **limits)))
    graph = SceneGraph.model_validate(events[-1].data["graph"])
    assert [e.data["object"] for e in events if e.type == "object"] == [o.model_dump(mode="json") for o in graph.objects]
    assert [e.data["relationship"] for e in events if e.type == "relationship"] == [
        r.model_dump(mode="json") for r in graph.relationships
    ]
    assert len(graph.objects) < len(raw.objects)
    raw_objects = {o.id: o for o in raw.objects}
    assert all(raw_objects[o.id] == o for o in graph.objects), "kept objects are decoded ones, unchanged"
    for label in {o.label for o in graph.objects}:
        boxes = [Box.from_object(o) for o in graph.objects if o.label == label]
        assert (iou_matrix(boxes, boxes) - np.eye(len(boxes)) <= 1e-9).all(), f"two kept {label} objects overlap"
    assert len(graph.relationships) <= len(raw.relationships)


def _quarter_turn_degrees(a: float, b: float) -> float:
    return abs(math.degrees(wrap_quarter_turn(a - b)))


def test_bundled_model_walls_follow_a_turned_room():
    """Test room 4 is turned by about 40 degrees. Aligned first, the decoded walls run along the room's walls.

    Decoded as uploaded, stage 6 put the walls of such rooms 1-5 degrees off, and a 10 cm wall that
    is 4 degrees off fails IoU 0.25.
    """
    writer = GraphWriter.from_pretrained(device="cpu")
    scene = generate_scene(scene_seed("test", 4), SynthConfig(make_gaussians=False))
    room_yaw = next(o.yaw for o in scene.graph.objects if o.label == "wall")
    assert 30 < _quarter_turn_degrees(room_yaw, 0.0) < 45
    graph = writer.generate(point_cloud=scene.point_cloud, options={"max_objects": 12, "max_relationships": 0, "max_new_tokens": 600})
    walls = [o for o in graph.objects if o.label == "wall"]
    assert len(walls) >= 3
    assert max(_quarter_turn_degrees(w.yaw, room_yaw) for w in walls) < 0.5
