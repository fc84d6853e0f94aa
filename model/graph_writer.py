"""``GraphWriter``: the public, in-process API — scans in, ``schemas.SceneGraph`` out."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import torch

from graphwrit3r.model.alignment import YawAlignment, scan_alignment
from graphwrit3r.model.checkpoint import default_model_dir, load_checkpoint, save_checkpoint
from graphwrit3r.model.decoding import DecodeEvent, DecodeRequest, DecodeResult, GrammarTokenizer, decode
from graphwrit3r.model.duplicates import DuplicateMerger, merge_duplicates
from graphwrit3r.model.grammar import BinVocabulary
from graphwrit3r.model.inputs import PreparedScene, prepare_scene
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.language import binned_object_to_scene, binned_relationship_to_scene, object_to_binned
from graphwrit3r.model.network import GraphWriterModel
from graphwrit3r.model.prompt import PromptBuilder
from graphwrit3r.model.tokenizer import bin_token_ids
from graphwrit3r.schemas import (
    BinnedObject,
    GenerateOptions,
    ModelInfo,
    Relationship,
    ScanInput,
    SceneGraph,
    SceneObject,
    wrap_yaw,
)


def scan_inputs(point_cloud: PointCloud | None, gaussians: GaussianSplat | None) -> list[ScanInput]:
    """Describe the uploaded scans from their reader reports (or their sizes when unread)."""
    entries = []
    for scan in (point_cloud, gaussians):
        if scan is None:
            continue
        report = scan.report
        entries.append(
            ScanInput(
                modality=scan.modality.value,
                format=report.format if report else "array",
                count=report.count if report else len(scan),
                kept=report.kept if report else len(scan),
                dropped=dict(report.dropped) if report else {},
            )
        )
    return entries


class GraphWriter:
    """One loaded checkpoint. Thread-compatible: callers serialise calls (the server's worker does)."""

    def __init__(self, model: GraphWriterModel, tokenizer) -> None:
        self.model = model.eval()
        self.tokenizer = tokenizer
        self.config = model.config
        ids = bin_token_ids(tokenizer, self.config.bins.num_bins)
        self.grammar_tokenizer = GrammarTokenizer(
            tokenizer, BinVocabulary(self.config.bins.num_bins, tuple(ids) if ids else None)
        )
        self.prompt = PromptBuilder(tokenizer, self.config.prompt)
        self.warmed_up = False

    # --- loading -----------------------------------------------------------------------------

    @classmethod
    def from_pretrained(cls, path: str | Path | None = None, device: str | None = None, dtype: str | None = None) -> GraphWriter:
        """Load a local checkpoint directory (ours or SpatialLM 1.1's); None loads the bundled default."""
        directory = Path(path) if path is not None else default_model_dir()
        if not directory.is_dir():
            raise FileNotFoundError(f"model directory {directory} does not exist")
        model, tokenizer = load_checkpoint(directory, device=device, dtype=dtype)
        return cls(model, tokenizer)

    def save_pretrained(self, directory: str | Path) -> Path:
        return save_checkpoint(self.model, self.tokenizer, directory)

    @property
    def info(self) -> ModelInfo:
        return ModelInfo(name=self.config.name, version=self.config.version)

    def warmup(self) -> None:
        """Run one tiny scene end to end so the first request pays no lazy-init cost."""
        import numpy as np

        rng = np.random.default_rng(0)
        cloud = PointCloud(xyz=rng.random((256, 3), dtype=np.float32), rgb=rng.random((256, 3), dtype=np.float32))
        self.generate(point_cloud=cloud, options=GenerateOptions(max_objects=1, max_relationships=0, max_new_tokens=128))
        self.warmed_up = True

    # --- inference ---------------------------------------------------------------------------

    def prepare(
        self, point_cloud: PointCloud | None, gaussians: GaussianSplat | None, seed: int = 0, align_walls: bool = True
    ) -> PreparedScene:
        """Voxelize the scans, first turned so their walls run along x and y (``model/alignment.py``)."""
        alignment = scan_alignment(point_cloud, gaussians, seed=seed) if align_walls else YawAlignment()
        scene = prepare_scene(
            None if point_cloud is None else alignment.point_cloud(point_cloud),
            None if gaussians is None else alignment.gaussians(gaussians),
            cell_size=self.config.cell_size,
            max_voxels=self.config.max_input_voxels,
            seed=seed,
            bin_margin=self.config.bin_origin_margin,
        )
        scene.alignment = alignment
        return scene

    def stream_batch(
        self, requests: Sequence[dict], should_stop: Callable[[], bool] | None = None
    ) -> Iterator[DecodeEvent]:
        """Decode several scenes together; yields events tagged with the scene index, ending with "graph" events."""
        started = time.perf_counter()
        options = [GenerateOptions.model_validate(r.get("options") or {}) for r in requests]
        for i in range(len(requests)):
            yield DecodeEvent("stage", {"stage": "voxelize"}, i)
        prepared = [
            self.prepare(r.get("point_cloud"), r.get("gaussians"), seed=o.seed or 0, align_walls=o.align_walls)
            for r, o in zip(requests, options, strict=True)
        ]
        t_vox = time.perf_counter()
        for i in range(len(requests)):
            yield DecodeEvent("stage", {"stage": "encode"}, i)
        with torch.inference_mode():
            encoded = self.model.encode(prepared)
            projected = [self.model.project(e) for e in encoded]
            decode_requests = []
            given_all = []
            for scene, tokens, opt in zip(prepared, projected, options, strict=True):
                given = None
                if opt.objects is not None:
                    given = [
                        object_to_binned(scene.alignment.given_to_aligned(o), scene.bin_origin, self.config.bins, k)
                        for k, o in enumerate(opt.objects)
                    ]
                given_all.append(given)
                decode_requests.append(DecodeRequest(self.prompt.embeds(self.model, tokens, given), opt, given))
        t_enc = time.perf_counter()
        for i in range(len(requests)):
            yield DecodeEvent("stage", {"stage": "decode"}, i)
        results: dict[int, DecodeResult] = {}
        mergers = [DuplicateMerger(_merge_iou(o)) for o in options]
        for item in decode(
            self.model.llm, self.grammar_tokenizer, decode_requests, pad_token_id=self.config.pad_token_id, should_stop=should_stop
        ):
            if isinstance(item, tuple):
                results[item[0]] = item[1]
                continue
            public = self._to_public_event(item, prepared[item.scene], options[item.scene], mergers[item.scene])
            if public is not None:
                yield public
        t_dec = time.perf_counter()
        timings = {
            "voxelize": (t_vox - started) * 1000,
            "encode": (t_enc - t_vox) * 1000,
            "decode": (t_dec - t_enc) * 1000,
        }
        for i, request in enumerate(requests):
            graph = self._graph(results[i], prepared[i], options[i], request, timings)
            data = {"graph": graph.model_dump(mode="json"), "tokens": results[i].tokens, "text": results[i].text}
            yield DecodeEvent("graph", data, i)

    def _to_public_event(
        self, event: DecodeEvent, scene: PreparedScene, options: GenerateOptions, merger: DuplicateMerger
    ) -> DecodeEvent | None:
        """The event in the input frame with public ids; None for an object or edge that merging removed."""
        if event.type == "object":
            obj = self._scene_object(BinnedObject(**event.data["object"]), scene, event.data["confidence"])
            if not merger.add(obj):
                return None
            return DecodeEvent("object", {"object": obj.model_dump(mode="json")}, event.scene)
        if event.type == "relationship":
            data = dict(event.data["relationship"])
            if options.objects is not None:
                data["subject"] = options.objects[data["subject"]].id
                data["object"] = options.objects[data["object"]].id
            rel = merger.relationship(Relationship(**data, confidence=event.data["confidence"]))
            if rel is None:
                return None
            return DecodeEvent("relationship", {"relationship": rel.model_dump(mode="json")}, event.scene)
        return event

    def _scene_object(self, obj: BinnedObject, scene: PreparedScene, confidence: float) -> SceneObject:
        """A decoded box in metres, in the input frame."""
        return scene.alignment.object_to_input(binned_object_to_scene(obj, scene.bin_origin, self.config.bins, confidence))

    def _graph(self, result: DecodeResult, scene: PreparedScene, options: GenerateOptions, request: dict, timings: dict) -> SceneGraph:
        if options.objects is not None:
            objects = [SceneObject(**o.model_dump() | {"yaw": wrap_yaw(o.yaw)}) for o in options.objects]
            id_map = {k: o.id for k, o in enumerate(options.objects)}
        else:
            objects = [self._scene_object(o, scene, c) for o, c in zip(result.objects, result.object_confidence, strict=True)]
            id_map = {o.id: o.id for o in objects}
        relationships = [
            binned_relationship_to_scene(rel, conf).model_copy(update={"subject": id_map[rel.subject], "object": id_map[rel.object]})
            for rel, conf in zip(result.relationships, result.relationship_confidence, strict=True)
        ]
        # The grammar allows repeated edges and the decoder repeats objects; a graph holds each once.
        objects, relationships = merge_duplicates(objects, relationships, _merge_iou(options))
        inputs = request.get("inputs") or scan_inputs(request.get("point_cloud"), request.get("gaussians"))
        return SceneGraph(
            model=self.info,
            inputs=inputs,
            objects=objects,
            relationships=relationships,
            timings_ms=dict(timings),
        )

    def stream(self, point_cloud=None, gaussians=None, options=None, inputs=None, should_stop=None) -> Iterator[DecodeEvent]:
        """Events of one scene as they happen: stage, progress, object, relationship, then graph."""
        request = {"point_cloud": point_cloud, "gaussians": gaussians, "options": options, "inputs": inputs}
        yield from self.stream_batch([request], should_stop=should_stop)

    def generate(
        self,
        point_cloud: PointCloud | None = None,
        gaussians: GaussianSplat | None = None,
        options: GenerateOptions | dict | None = None,
        inputs: list[ScanInput] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> SceneGraph:
        """The scene graph of one scan (a point cloud, splats, or both)."""
        return self.generate_batch(
            [{"point_cloud": point_cloud, "gaussians": gaussians, "options": options, "inputs": inputs}],
            should_stop=should_stop,
        )[0]

    def generate_batch(self, requests: Sequence[dict], should_stop: Callable[[], bool] | None = None) -> list[SceneGraph]:
        """Decode several scenes in one batch (left-padded, KV-cached); same graphs as one by one."""
        graphs: list[SceneGraph | None] = [None] * len(requests)
        for event in self.stream_batch(requests, should_stop=should_stop):
            if event.type == "graph":
                graphs[event.scene] = SceneGraph.model_validate(event.data["graph"])
        return graphs


def _merge_iou(options: GenerateOptions) -> float | None:
    """Given objects (relation-only mode) are the user's and are never merged; repeated edges still are."""
    return None if options.objects is not None else options.merge_iou
