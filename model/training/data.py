"""Training samples: an endless stream of fresh synthetic scenes (or a dataset directory).

A small fixed scene set is memorised within minutes, so by default every step draws scenes
never seen before (train-split seeds step*batch+i), with modality dropout per sample.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.language.codec import binned_to_text, graph_to_binned
from graphwrit3r.model.preprocess.scene import PreparedScene, prepare_scene
from graphwrit3r.model.training.cell_classes import object_classes, voxel_classes
from graphwrit3r.schemas import BinRanges, SceneGraph


@dataclass
class RawScene:
    name: str
    graph: SceneGraph
    point_cloud: PointCloud | None
    gaussians: GaussianSplat | None
    point_object_ids: np.ndarray | None = None  # [N] graph object id of each point (-1: none); synthetic scans
    splat_object_ids: np.ndarray | None = None  # [M] the same for each splat


@dataclass
class Sample:
    name: str
    modality: str  # "pcd" | "3dgs" | "both"
    scene: PreparedScene
    target_ids: list[int]
    graph: SceneGraph
    # per encoder input ("point" / "splat"): (voxel rows, class indices), see cell_classes.voxel_classes
    voxel_classes: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


def choose_modality(rng: np.random.Generator, p_drop_points: float, p_drop_splats: float) -> str:
    """Modality dropout: never both dropped."""
    if rng.random() < p_drop_points:
        return "3dgs"
    if rng.random() < p_drop_splats:
        return "pcd"
    return "both"


def make_sample(
    raw: RawScene, modality: str, tokenizer, bins: BinRanges, cell_size: float, max_voxels: int, seed: int, max_tokens: int,
    bin_margin: float = 0.0, class_names: Sequence[str] | None = None, framing: str = "robust",
) -> Sample:
    """``class_names``: also label the voxels with the classes of the objects in them (when the scan knows them)."""
    pc = raw.point_cloud if modality in ("pcd", "both") else None
    gs = raw.gaussians if modality in ("3dgs", "both") else None
    if pc is None and gs is None:
        pc, gs = raw.point_cloud, raw.gaussians
    scene = prepare_scene(pc, gs, cell_size=cell_size, max_voxels=max_voxels, seed=seed, bin_margin=bin_margin,
                          framing=framing)
    text = binned_to_text(graph_to_binned(raw.graph, scene.bin_origin, bins))
    ids = tokenizer.encode(text, add_special_tokens=False)[: max_tokens - 1] + [tokenizer.eos_token_id]
    labelled = {}
    if class_names:
        classes = object_classes(raw.graph, class_names)
        for key, object_ids, inputs in (("point", raw.point_object_ids, scene.point), ("splat", raw.splat_object_ids, scene.splat)):
            if inputs is not None and object_ids is not None and len(object_ids) == len(inputs.sample_voxel):
                labelled[key] = voxel_classes(inputs.sample_voxel, object_ids, classes)
    return Sample(raw.name, modality, scene, ids, raw.graph, labelled)


def synthetic_scene(split: str, index: int, synth_overrides: dict) -> RawScene:
    from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed

    scene = generate_scene(scene_seed(split, index), SynthConfig(**synth_overrides) if synth_overrides else None)
    return RawScene(
        scene.name, scene.graph, scene.point_cloud, scene.gaussians, scene.point_object_ids, scene.splat_object_ids
    )


def dataset_scenes(directory: str | Path) -> list[Path]:
    """Ground-truth files of a dataset directory (``NAME.graph.json`` beside ``NAME.ply``)."""
    return sorted(Path(directory).glob("*.graph.json"))


def load_dataset_scene(graph_path: Path) -> RawScene:
    from graphwrit3r.model.io import read_scan

    name = graph_path.name[: -len(".graph.json")]
    graph = SceneGraph.model_validate_json(graph_path.read_text())
    pcd_path = graph_path.with_name(f"{name}.ply")
    gs_path = graph_path.with_name(f"{name}.3dgs.ply")
    pc = read_scan(pcd_path) if pcd_path.exists() else None
    gs = read_scan(gs_path) if gs_path.exists() else None
    return RawScene(name, graph, pc, gs)


class SampleStream:
    """Batches of samples, produced by a background thread so generation overlaps training."""

    def __init__(self, make_batch, start_step: int, prefetch: int = 2) -> None:
        self._make_batch = make_batch
        self._queue: queue.Queue = queue.Queue(maxsize=prefetch)
        self._step = start_step
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="sample-stream")
        self._thread.start()

    def _run(self) -> None:
        step = self._step
        while not self._stop.is_set():
            try:
                batch = self._make_batch(step)
            except Exception as exc:  # surfaced in the training thread
                self._queue.put(exc)
                return
            while not self._stop.is_set():
                try:
                    self._queue.put(batch, timeout=0.5)
                    break
                except queue.Full:
                    continue
            step += 1

    def __iter__(self) -> Iterator[list[Sample]]:
        while True:
            item = self._queue.get()
            if isinstance(item, Exception):
                raise item
            yield item

    def close(self, timeout: float = 60.0) -> None:
        """Stop the producer and wait for it: a thread still inside torch at interpreter exit aborts the process."""
        self._stop.set()
        self._thread.join(timeout)
