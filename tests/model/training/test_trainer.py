"""The training loop on tiny hand-made scenes: loss goes down, gradients reach the right places."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.training import TrainConfig, Trainer
from graphwrit3r.model.training.data import RawScene
from graphwrit3r.schemas import Relationship, SceneGraph, SceneObject


def _scene(seed: int) -> RawScene:
    rng = np.random.default_rng(seed)
    objects = [
        SceneObject(id=0, label="floor", center=(1.5, 1.5, 0.05), size=(3, 3, 0.1), yaw=0.0),
        SceneObject(id=1, label="table", center=(0.8 + 0.5 * seed, 1.5, 0.4), size=(1, 0.6, 0.8), yaw=0.3),
    ]
    graph = SceneGraph(objects=objects, relationships=[Relationship(subject=1, predicate="standing on", object=0)])
    xyz = np.concatenate(
        [rng.uniform(-0.5, 0.5, (600, 3)) * np.array(o.size) + np.array(o.center) for o in objects]
    ).astype(np.float32)
    rgb = rng.random(xyz.shape).astype(np.float32)
    n = len(xyz)
    splats = GaussianSplat(
        xyz=xyz, rgb=rgb, opacity=np.full(n, 0.9, np.float32), scale=np.full((n, 3), 0.01, np.float32),
        quat=np.tile(np.array([1, 0, 0, 0], np.float32), (n, 1)),
    )
    return RawScene(f"s{seed}", graph, PointCloud(xyz=xyz, rgb=rgb), splats)


def _trainer(tmp_path, **overrides) -> Trainer:
    config = TrainConfig(
        out_dir=str(tmp_path / "run"), model_size="tiny", batch_size=2, lr=3e-3, eval_every=10_000,
        save_every=10_000, eval_scenes=1, eval_decode_scenes=0, log_every=1, p_drop_points=0.0, p_drop_splats=0.0,
        max_input_voxels=2000,
    )
    config = TrainConfig.from_dict(config.to_dict() | overrides)
    trainer = Trainer(config)
    scenes = [_scene(0), _scene(1)]
    trainer._raw = lambda split, index, modality="both": scenes[index % 2]
    return trainer


def test_twenty_steps_on_two_scenes_drive_the_loss_down(tmp_path):
    torch.manual_seed(0)
    trainer = _trainer(tmp_path, steps=20)
    trainer.train()
    records = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    ce = [r["ce"] for r in records if "ce" in r]
    assert len(ce) == 20
    assert ce[-1] < 0.6 * ce[0]
    assert (tmp_path / "run" / "last" / "model.safetensors").exists()


def test_resume_continues_from_the_last_step(tmp_path):
    trainer = _trainer(tmp_path, steps=3)
    trainer.train()
    resumed = _trainer(tmp_path, steps=5)
    assert resumed.step == 3
    resumed.train()
    assert resumed.step == 5


def test_alignment_gradient_reaches_only_the_splat_encoder(tmp_path):
    trainer = _trainer(tmp_path, steps=10)
    batch = trainer.make_batch(0)
    assert all(s.modality == "both" for s in batch)
    losses = trainer.batch_loss(batch, step=0)
    trainer.model.zero_grad()
    losses["align_total"].backward()
    point_grads = [p.grad for p in trainer.model.point_backbone.parameters() if p.grad is not None]
    splat_grads = [p.grad for p in trainer.model.splat_backbone.parameters() if p.grad is not None]
    llm_grads = [p.grad for p in trainer.model.llm.parameters() if p.grad is not None]
    assert not point_grads or all(float(g.abs().sum()) == 0 for g in point_grads)
    assert splat_grads and any(float(g.abs().sum()) > 0 for g in splat_grads)
    assert not llm_grads or all(float(g.abs().sum()) == 0 for g in llm_grads)


def test_scan_usage_metrics_see_a_decoder_that_ignores_the_scan(tmp_path):
    trainer = _trainer(tmp_path, steps=1, eval_scenes=2)
    trainer._raw = lambda split, index, modality="both": _scene(index)
    usage = trainer._scan_usage(trainer.validation_samples())
    assert usage["val_token_spread"] > 0.05
    with torch.no_grad():  # a projector that outputs one constant vector: the scan carries nothing
        trainer.model.point_proj[2].weight.zero_()
        trainer.model.point_proj[2].bias.fill_(0.1)
        trainer.model.position_proj.weight.zero_()
    trainer.model.eval()
    ignored = trainer._scan_usage(trainer.validation_samples())
    assert ignored["val_token_spread"] < 1e-6
    metrics = trainer.evaluate()
    # not bit-equal: the two scans have different token counts, so positions shift
    assert abs(metrics["val_loss_swapped"] - metrics["val_loss"]) < 1e-3


def test_first_scene_moves_the_batches_to_unseen_rooms(tmp_path):
    seen: list[int] = []

    def recording_raw(split: str, index: int, modality: str = "both") -> RawScene:
        seen.append(index)
        return _scene(index % 2)

    for directory, first_scene in (("first", 0), ("continued", 1000)):
        trainer = _trainer(tmp_path / directory, steps=1, first_scene=first_scene)
        trainer._raw = recording_raw
        trainer.make_batch(3)
    assert seen == [6, 7, 1006, 1007]


def test_a_continuation_run_keeps_the_provenance_of_the_run_it_started_from(tmp_path):
    first = _trainer(tmp_path / "a", steps=1)
    first.train()
    second = _trainer(tmp_path / "b", steps=1, init_from=str(tmp_path / "a" / "run" / "last"), first_scene=2)
    record = second.model.config.training
    assert record["config"]["first_scene"] == 2
    assert record["started_from"]["config"]["out_dir"] == str(tmp_path / "a" / "run")
    second.train()
    resumed = _trainer(tmp_path / "b", steps=2, init_from=str(tmp_path / "a" / "run" / "last"), first_scene=2)
    assert resumed.step == 1
    assert resumed.model.config.training["config"]["steps"] == 2
    assert resumed.model.config.training["started_from"]["config"]["out_dir"] == str(tmp_path / "a" / "run")


def test_model_changes_turn_a_coarse_checkpoint_into_a_fine_token_model_that_learns(tmp_path):
    first = _trainer(tmp_path / "a", steps=1)
    first.train()
    second = _trainer(
        tmp_path / "b", steps=3, init_from=str(tmp_path / "a" / "run" / "last"), model_changes={"fine_tokens": True}
    )
    assert second.model.config.fine_tokens
    assert not second.model.fine_proj.weight.any()  # starts as the coarse model
    second.train()
    assert second.model.fine_proj.weight.abs().sum() > 0  # the fine features get gradient
    resumed = _trainer(tmp_path / "b", steps=3)  # the saved config keeps the change
    assert resumed.model.config.fine_tokens and resumed.step == 3


def _labelled(seed: int, keep: int = 1200) -> RawScene:
    """``_scene(seed)`` whose samples know their object (the first ``keep`` of them: a smaller scan)."""
    raw = _scene(seed)
    ids = np.repeat([0, 1], 600).astype(np.int32)[:keep]
    cloud = PointCloud(xyz=raw.point_cloud.xyz[:keep], rgb=raw.point_cloud.rgb[:keep])
    g = raw.gaussians
    splats = GaussianSplat(xyz=g.xyz[:keep], rgb=g.rgb[:keep], opacity=g.opacity[:keep], scale=g.scale[:keep], quat=g.quat[:keep])
    return RawScene(raw.name, raw.graph, cloud, splats, ids, ids)


def _cell_class_trainer(tmp_path, scenes: list[RawScene], **overrides) -> Trainer:
    """A fine model with a fresh cell class head (from a 1-step coarse run) that trains on ``scenes``."""
    _trainer(tmp_path / "a", steps=1).train()
    trainer = _trainer(
        tmp_path / "b", init_from=str(tmp_path / "a" / "run" / "last"), cell_class_weight=1.0,
        model_changes={"fine_tokens": True, "cell_class_head": True}, **overrides,
    )
    trainer._raw = lambda split, index, modality="both": scenes[index % len(scenes)]
    return trainer


def test_the_cell_class_loss_trains_a_head_on_the_fine_cells_of_each_modality(tmp_path):
    labelled = [_labelled(0), _labelled(1)]
    second = _cell_class_trainer(tmp_path, labelled, steps=4)
    assert not second.model.cell_class_head.weight.any()
    sample = second.make_batch(0)[0]
    assert set(sample.voxel_classes) == {"point", "splat"}
    labels = second.model.config.trained_labels
    assert set(sample.voxel_classes["point"][1].tolist()) == {labels.index("floor"), labels.index("table")}
    second.train()
    records = [json.loads(line) for line in (tmp_path / "b" / "run" / "metrics.jsonl").read_text().splitlines()]
    terms = [r["cell_class"] for r in records if "cell_class" in r]
    assert len(terms) == 4 and terms[-1] < terms[0]
    assert second.model.cell_class_head.weight.abs().sum() > 0


def test_evaluation_with_cell_classes_swaps_each_scan_with_its_own_labels(tmp_path):
    # Rooms of different voxel counts: a room's labels must never index another room's voxels.
    trainer = _cell_class_trainer(tmp_path, [_labelled(0), _labelled(1, keep=700)], steps=1, eval_scenes=2)
    samples = trainer.validation_samples()
    assert len(samples[0].scene.point.grid_coord) > len(samples[1].scene.point.grid_coord)
    metrics = trainer.evaluate()
    assert np.isfinite(metrics["val_loss_swapped"]) and np.isfinite(metrics["val_cell_class"])


def test_a_cell_class_weight_without_a_head_is_refused(tmp_path):
    with pytest.raises(ValueError, match="cell class head"):
        _trainer(tmp_path, steps=1, cell_class_weight=0.5)


def test_the_provenance_records_the_generator_version():
    from graphwrit3r.model.synth import GENERATOR_PRESETS
    from graphwrit3r.model.training.config import TrainConfig
    from graphwrit3r.model.training.trainer import _training_record

    assert _training_record(TrainConfig(), None, False)["generator_version"] == "2"
    assert _training_record(TrainConfig(synth=dict(GENERATOR_PRESETS["v3"])), None, False)["generator_version"] == "3"
    assert "generator_version" not in _training_record(TrainConfig(data_dir="data/train"), None, False)
