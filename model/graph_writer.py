"""``GraphWriter``: the public, in-process API — scans in, ``schemas.SceneGraph`` out."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path

import torch

from graphwrit3r.model.checkpoint.store import default_model_dir, load_checkpoint, save_checkpoint
from graphwrit3r.model.generation.decoding import (
    DecodeEvent,
    DecodeRequest,
    DecodeResult,
    GenerationCancelled,
    GrammarTokenizer,
    decode,
)
from graphwrit3r.model.generation.scene_run import SceneRequest, SceneRun
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.language.codec import RELATIONSHIPS_OPEN, object_to_binned
from graphwrit3r.model.language.grammar import BinVocabulary
from graphwrit3r.model.language.prompt import PromptBuilder
from graphwrit3r.model.language.tokenizer import bin_token_ids
from graphwrit3r.model.network import GraphWriterModel
from graphwrit3r.model.preprocess.scene import PreparedScene, prepare_scene
from graphwrit3r.model.preprocess.upright import upright_scans
from graphwrit3r.model.tiling.writer import TilingLimits, stream_partitioned, wants_partition
from graphwrit3r.schemas import (
    Frame,
    GenerateOptions,
    ModelInfo,
    RelationPass,
    ScanInput,
    SceneGraph,
    UpAxis,
)
from graphwrit3r.schemas.options import Partition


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
        self.tiling = TilingLimits()  # scans larger than one room (model/tiling); the server sets its limits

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
        self,
        point_cloud: PointCloud | None,
        gaussians: GaussianSplat | None,
        seed: int = 0,
        align_walls: bool = True,
        up_axis: UpAxis = UpAxis.Z,
    ) -> PreparedScene:
        """Voxelize the scans, first turned upright and onto their walls (``model/preprocess/upright.py``)."""
        upright = upright_scans(point_cloud, gaussians, up_axis, align_walls, seed=seed)
        scene = prepare_scene(
            upright.point_cloud,
            upright.gaussians,
            cell_size=self.config.cell_size,
            max_voxels=self.config.max_input_voxels,
            seed=seed,
            bin_margin=self.config.bin_origin_margin,
            framing=self.config.framing,
        )
        scene.wall_alignment = upright.wall_alignment
        scene.gravity = upright.gravity
        return scene

    def stream_batch(
        self, requests: Sequence[SceneRequest | dict], should_stop: Callable[[], bool] | None = None
    ) -> Iterator[DecodeEvent]:
        """Decode several scenes together; yields events tagged with the scene index, ending with "graph" events.

        A request is a :class:`SceneRequest` or a mapping of its fields (its options validated here).
        """
        scenes = [self._with_trained_vocabulary(SceneRequest.of(r)) for r in requests]
        if any(wants_partition(s, s.options, self.tiling) for s in scenes):
            yield from self._stream_partitioned(scenes, should_stop)
            return
        yield from self._stream_rooms(scenes, should_stop)

    def _stream_rooms(self, scenes: list[SceneRequest], should_stop: Callable[[], bool] | None) -> Iterator[DecodeEvent]:
        """The pipeline for room-sized scans: voxelize -> ground -> encode -> decode -> relate -> graph."""
        started = time.perf_counter()
        for i in range(len(scenes)):
            yield DecodeEvent("stage", {"stage": "voxelize"}, i)
        runs = [SceneRun.start(s, self._prepare(s), self.config.bins) for s in scenes]
        _stop_if_asked(should_stop)  # a cancel during voxelizing or encoding need not wait for the first decode step
        t_vox = time.perf_counter()
        for i in range(len(runs)):
            yield DecodeEvent("stage", {"stage": "encode"}, i)
        with torch.inference_mode():
            encoded = self.model.encode([run.prepared for run in runs])
            first_pass = []
            for run, cells in zip(runs, encoded, strict=True):
                run.scan_tokens = self.model.project(cells)
                first_pass.append(self._first_pass(run))
        _stop_if_asked(should_stop)
        t_enc = time.perf_counter()
        for i in range(len(runs)):
            yield DecodeEvent("stage", {"stage": "decode"}, i)
        everyone = list(range(len(runs)))
        yield from self._run_decode(runs, everyone, first_pass, should_stop)
        t_dec = time.perf_counter()
        timings = {
            "voxelize": (t_vox - started) * 1000,
            "encode": (t_enc - t_vox) * 1000,
            "decode": (t_dec - t_enc) * 1000,
        }
        second = [i for i in everyone if _separate_pass(runs[i].options) and _can_relate(runs[i])]
        for i in everyone:
            if i not in second:
                runs[i].result.prompt_kv = None  # no relationships pass will start from it
        if second:
            for i in second:
                yield DecodeEvent("stage", {"stage": "relate"}, i)
            first_results = {i: runs[i].result for i in second}
            with torch.inference_mode():
                second_pass = [self._relationships_pass(runs[i]) for i in second]
            yield from self._run_decode(runs, second, second_pass, should_stop, tokens_before=True)
            for i in second:
                runs[i].result = _joined(first_results[i], runs[i].result)
            timings["relate"] = (time.perf_counter() - t_dec) * 1000
        for i, run in enumerate(runs):
            data = {"graph": self._graph(run, timings), "tokens": run.result.tokens, "text": run.result.text}
            yield DecodeEvent("graph", data, i)

    def _prepare(self, scene: SceneRequest) -> PreparedScene:
        options = scene.options
        return self.prepare(scene.point_cloud, scene.gaussians, seed=options.seed or 0,
                            align_walls=options.align_walls, up_axis=options.up_axis)

    def _first_pass(self, run: SceneRun) -> DecodeRequest:
        """The objects pass (joint: objects and relationships; relation-only: relationships of the given objects)."""
        opt = run.options
        given = None
        if opt.objects is not None:
            given = [
                object_to_binned(run.prepared.wall_alignment.given_to_aligned(o), run.prepared.bin_origin, self.config.bins, k)
                for k, o in enumerate(opt.objects)
            ]
        separate = given is None and _separate_pass(opt)
        if separate:
            opt = opt.model_copy(update={"max_relationships": 0})
        end_objects = partial(run.merger.runaway, opt.max_repeats)
        run.start_pass(run.given_ids, decodes_objects=given is None)
        # kept for the relationships pass, whose prompt is this one and then the kept objects
        return DecodeRequest(self.prompt.embeds(self.model, run.scan_tokens, given), opt, given, end_objects,
                             keep_prompt_kv=separate)

    def _relationships_pass(self, run: SceneRun) -> DecodeRequest:
        """The relationships pass: the prompt holds the kept objects, renumbered by their position."""
        given = [binned.model_copy(update={"id": k}) for k, (binned, _) in enumerate(run.kept)]
        budget = run.options.model_copy(update={"max_new_tokens": run.options.max_new_tokens - run.result.tokens})
        run.start_pass([public.id for _, public in run.kept], decodes_objects=False)
        return DecodeRequest(self.prompt.embeds(self.model, run.scan_tokens, given), budget, given,
                             prompt_kv=run.result.prompt_kv)

    def _stream_partitioned(
        self, scenes: list[SceneRequest], should_stop: Callable[[], bool] | None
    ) -> Iterator[DecodeEvent]:
        """A batch holding a scan larger than one room: each such scan is partitioned and its regions
        decoded together (``model/tiling/writer.py``); the others are decoded one by one as usual."""
        for i, scene in enumerate(scenes):
            if wants_partition(scene, scene.options, self.tiling):
                yield from stream_partitioned(self, scene, self.tiling, should_stop, scene=i)
                continue
            single = replace(scene, options=scene.options.model_copy(update={"partition": Partition.OFF}))
            for event in self._stream_rooms([single], should_stop):
                event.scene = i
                yield event

    def _with_trained_vocabulary(self, scene: SceneRequest) -> SceneRequest:
        """``scene`` restricted to the model's trained words unless its options name their own or ask for open text.

        Why: every trained word is one token, and free text lets a small model wander from a word
        into bin numbers and JSON pieces (one bundled model did so in 7 % of its predicates from
        point clouds and 20 % with both scans, e.g. "10}]}").
        """
        options = scene.options
        if options.open_vocabulary:
            return scene
        update = {}
        if options.labels is None and self.config.trained_labels:
            update["labels"] = list(self.config.trained_labels)
        if options.predicates is None and self.config.trained_predicates:
            update["predicates"] = list(self.config.trained_predicates)
        return replace(scene, options=options.model_copy(update=update)) if update else scene

    def _run_decode(
        self,
        runs: list[SceneRun],
        scenes: list[int],
        decode_requests: list[DecodeRequest],
        should_stop: Callable[[], bool] | None,
        tokens_before: bool = False,
    ) -> Iterator[DecodeEvent]:
        """One batched decode of ``decode_requests`` (for batch scenes ``scenes``): public events out,
        each scene's result kept on its run. ``tokens_before``: progress counts the earlier pass's tokens too."""
        offsets = [runs[i].result.tokens if tokens_before else 0 for i in scenes]
        for item in decode(
            self.model.llm, self.grammar_tokenizer, decode_requests, pad_token_id=self.config.pad_token_id, should_stop=should_stop
        ):
            if isinstance(item, tuple):
                run = runs[scenes[item[0]]]
                run.result = item[1]
                run.pass_ended(item[1])
                continue
            i = scenes[item.scene]
            if item.type == "progress" and tokens_before:
                item.data = item.data | {"tokens": item.data["tokens"] + offsets[item.scene]}
            item.scene = i
            public = _public_event(item, runs[i])
            if public is not None:
                yield public

    def _graph(self, run: SceneRun, timings: dict) -> SceneGraph:
        """The scene's graph: the elements merging and grounding kept as they were decoded."""
        timings = dict(timings)
        warnings = []
        if run.grounding is not None:
            warnings = run.grounding.warnings()
            timings["ground"] = run.grounding.seconds * 1000
        graph = SceneGraph(
            model=self.info,
            inputs=run.request.scan_inputs(),
            objects=list(run.objects),
            relationships=list(run.relationships),
            timings_ms=timings,
            warnings=warnings,
        )
        if not run.prepared.gravity.is_identity:
            graph.frame = Frame(to_input=run.prepared.gravity.inverse().matrix())
        return graph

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
                graphs[event.scene] = event.data["graph"]
        return graphs


def _separate_pass(options: GenerateOptions) -> bool:
    """Whether the relationships get their own pass over the decoded objects (never in relation-only mode)."""
    return options.objects is None and options.relation_pass is RelationPass.SEPARATE


def _can_relate(run: SceneRun) -> bool:
    """A relationships pass needs two objects, room for a relationship and tokens left."""
    options = run.options
    return len(run.kept) >= 2 and options.max_relationships > 0 and options.max_new_tokens > run.result.tokens


def _public_event(event: DecodeEvent, run: SceneRun) -> DecodeEvent | None:
    """A decode event as the stream shows it: elements in the input frame with public ids, as JSON;
    None for an object or edge that merging or grounding removed."""
    if event.type == "object":
        obj = run.object_decoded(event.data["object"], event.data["confidence"])
        return None if obj is None else DecodeEvent("object", {"object": obj.model_dump(mode="json")}, event.scene)
    if event.type == "relationship":
        rel = run.relationship_decoded(event.data["relationship"], event.data["confidence"])
        return None if rel is None else DecodeEvent("relationship", {"relationship": rel.model_dump(mode="json")}, event.scene)
    return event


def _joined(objects: DecodeResult, relationships: DecodeResult) -> DecodeResult:
    """One result from the objects pass and the relationships pass.

    Tokens add up; the text is two JSON lines: the objects document, then ``{"relationships":[...]}``
    whose ids are positions in the kept-object list the second prompt held.
    """
    second_line = "{" + RELATIONSHIPS_OPEN + relationships.text.removeprefix("]," + RELATIONSHIPS_OPEN)
    return DecodeResult(
        objects=objects.objects,
        object_confidence=objects.object_confidence,
        relationships=relationships.relationships,
        relationship_confidence=relationships.relationship_confidence,
        tokens=objects.tokens + relationships.tokens,
        text=objects.text + "\n" + second_line,
        stop_reason=relationships.stop_reason,
    )


def _stop_if_asked(should_stop: Callable[[], bool] | None) -> None:
    if should_stop is not None and should_stop():
        raise GenerationCancelled("generation cancelled")
