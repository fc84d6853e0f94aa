"""``GraphWriter``: the public, in-process API — scans in, ``schemas.SceneGraph`` out."""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Iterator, Sequence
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
from graphwrit3r.model.generation.merging import DuplicateMerger, merge_duplicates
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.io.types import GaussianSplat, PointCloud, scan_input
from graphwrit3r.model.language.codec import (
    RELATIONSHIPS_OPEN,
    binned_object_to_scene,
    binned_relationship_to_scene,
    object_to_binned,
)
from graphwrit3r.model.language.grammar import BinVocabulary
from graphwrit3r.model.language.prompt import PromptBuilder
from graphwrit3r.model.language.tokenizer import bin_token_ids
from graphwrit3r.model.network import GraphWriterModel
from graphwrit3r.model.preprocess.scene import PreparedScene, prepare_scene
from graphwrit3r.model.preprocess.upright import upright_scans
from graphwrit3r.model.tiling.writer import TilingLimits, stream_partitioned, wants_partition
from graphwrit3r.schemas import (
    BinnedObject,
    Frame,
    GenerateOptions,
    Grounding,
    ModelInfo,
    RelationPass,
    Relationship,
    ScanInput,
    SceneGraph,
    SceneObject,
    UpAxis,
    wrap_yaw,
)
from graphwrit3r.schemas.options import Partition


def scan_inputs(point_cloud: PointCloud | None, gaussians: GaussianSplat | None) -> list[ScanInput]:
    """Describe the uploaded scans from their reader reports (or their sizes when unread)."""
    return [scan_input(scan) for scan in (point_cloud, gaussians) if scan is not None]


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
        self, requests: Sequence[dict], should_stop: Callable[[], bool] | None = None
    ) -> Iterator[DecodeEvent]:
        """Decode several scenes together; yields events tagged with the scene index, ending with "graph" events."""
        started = time.perf_counter()
        options = [self._with_trained_vocabulary(GenerateOptions.model_validate(r.get("options") or {})) for r in requests]
        if any(wants_partition(r, o, self.tiling) for r, o in zip(requests, options, strict=True)):
            yield from self._stream_partitioned(requests, options, should_stop)
            return
        for i in range(len(requests)):
            yield DecodeEvent("stage", {"stage": "voxelize"}, i)
        prepared = [
            self.prepare(r.get("point_cloud"), r.get("gaussians"), seed=o.seed or 0, align_walls=o.align_walls, up_axis=o.up_axis)
            for r, o in zip(requests, options, strict=True)
        ]
        groundings = [_grounding(scene, o) for scene, o in zip(prepared, options, strict=True)]
        _stop_if_asked(should_stop)  # a cancel during voxelizing or encoding need not wait for the first decode step
        t_vox = time.perf_counter()
        for i in range(len(requests)):
            yield DecodeEvent("stage", {"stage": "encode"}, i)
        given_ids: list[list[int] | None] = [None if o.objects is None else [g.id for g in o.objects] for o in options]
        mergers = [DuplicateMerger(_merge_iou(o)) for o in options]
        with torch.inference_mode():
            encoded = self.model.encode(prepared)
            projected = [self.model.project(e) for e in encoded]
            first_pass = []
            for scene, tokens, opt, merger in zip(prepared, projected, options, mergers, strict=True):
                given = None
                if opt.objects is not None:
                    given = [
                        object_to_binned(scene.wall_alignment.given_to_aligned(o), scene.bin_origin, self.config.bins, k)
                        for k, o in enumerate(opt.objects)
                    ]
                elif _separate_pass(opt):
                    opt = opt.model_copy(update={"max_relationships": 0})
                end_objects = partial(merger.runaway, opt.max_repeats)
                first_pass.append(DecodeRequest(self.prompt.embeds(self.model, tokens, given), opt, given, end_objects))
        _stop_if_asked(should_stop)
        t_enc = time.perf_counter()
        for i in range(len(requests)):
            yield DecodeEvent("stage", {"stage": "decode"}, i)
        everyone = list(range(len(requests)))
        results = yield from self._run_decode(first_pass, everyone, prepared, options, mergers, groundings, given_ids, should_stop)
        t_dec = time.perf_counter()
        timings = {
            "voxelize": (t_vox - started) * 1000,
            "encode": (t_enc - t_vox) * 1000,
            "decode": (t_dec - t_enc) * 1000,
        }
        decoded = [self._decoded_objects(results[i], prepared[i], options[i]) for i in everyone]
        kept = [_kept(pairs, options[i], groundings[i]) for i, pairs in enumerate(decoded)]
        second = [i for i in everyone if _separate_pass(options[i]) and _can_relate(options[i], results[i], kept[i])]
        if second:
            for i in second:
                yield DecodeEvent("stage", {"stage": "relate"}, i)
                given_ids[i] = [public.id for _, public in kept[i]]
            with torch.inference_mode():
                second_pass = []
                for i in second:
                    given = [binned.model_copy(update={"id": k}) for k, (binned, _) in enumerate(kept[i])]
                    budget = options[i].model_copy(update={"max_new_tokens": options[i].max_new_tokens - results[i].tokens})
                    second_pass.append(DecodeRequest(self.prompt.embeds(self.model, projected[i], given), budget, given))
            related = yield from self._run_decode(
                second_pass, second, prepared, options, mergers, groundings, given_ids, should_stop, [results[i].tokens for i in second]
            )
            for i in second:
                results[i] = _joined(results[i], related[i])
            timings["relate"] = (time.perf_counter() - t_dec) * 1000
        for i, request in enumerate(requests):
            scene_objects = [public for _, public in decoded[i]]  # _graph merges them as the stream did
            graph = self._graph(scene_objects, self._relationships(results[i], given_ids[i]), options[i], request, timings, groundings[i])
            if not prepared[i].gravity.is_identity:
                graph.frame = Frame(to_input=prepared[i].gravity.inverse().matrix())
            data = {"graph": graph, "tokens": results[i].tokens, "text": results[i].text}
            yield DecodeEvent("graph", data, i)

    def _stream_partitioned(
        self, requests: Sequence[dict], options: list[GenerateOptions], should_stop: Callable[[], bool] | None
    ) -> Iterator[DecodeEvent]:
        """A batch holding a scan larger than one room: each such scan is partitioned and its regions
        decoded together (``model/tiling/writer.py``); the others are decoded one by one as usual."""
        for i, (request, opt) in enumerate(zip(requests, options, strict=True)):
            if wants_partition(request, opt, self.tiling):
                yield from stream_partitioned(self, request, opt, self.tiling, should_stop, scene=i)
                continue
            single = dict(request) | {"options": opt.model_copy(update={"partition": Partition.OFF})}
            for event in self.stream_batch([single], should_stop=should_stop):
                event.scene = i
                yield event

    def _with_trained_vocabulary(self, options: GenerateOptions) -> GenerateOptions:
        """``options`` restricted to the model's trained words unless they name their own or ask for open text.

        Why: every trained word is one token, and free text lets a small model wander from a word
        into bin numbers and JSON pieces (one bundled model did so in 7 % of its predicates from
        point clouds and 20 % with both scans, e.g. "10}]}").
        """
        if options.open_vocabulary:
            return options
        update = {}
        if options.labels is None and self.config.trained_labels:
            update["labels"] = list(self.config.trained_labels)
        if options.predicates is None and self.config.trained_predicates:
            update["predicates"] = list(self.config.trained_predicates)
        return options.model_copy(update=update) if update else options

    def _run_decode(
        self,
        decode_requests: list[DecodeRequest],
        scenes: list[int],
        prepared: list[PreparedScene],
        options: list[GenerateOptions],
        mergers: list[DuplicateMerger],
        groundings: list[SceneGrounding | None],
        given_ids: list[list[int] | None],
        should_stop: Callable[[], bool] | None,
        tokens_before: list[int] | None = None,
    ) -> Generator[DecodeEvent, None, dict[int, DecodeResult]]:
        """One batched decode of ``decode_requests`` (for batch scenes ``scenes``); public events out, results returned."""
        results: dict[int, DecodeResult] = {}
        for item in decode(
            self.model.llm, self.grammar_tokenizer, decode_requests, pad_token_id=self.config.pad_token_id, should_stop=should_stop
        ):
            if isinstance(item, tuple):
                results[scenes[item[0]]] = item[1]
                continue
            i = scenes[item.scene]
            if item.type == "progress" and tokens_before is not None:
                item.data = item.data | {"tokens": item.data["tokens"] + tokens_before[item.scene]}
            item.scene = i
            public = self._to_public_event(item, prepared[i], options[i], mergers[i], groundings[i], given_ids[i])
            if public is not None:
                yield public
        return results

    def _to_public_event(
        self,
        event: DecodeEvent,
        scene: PreparedScene,
        options: GenerateOptions,
        merger: DuplicateMerger,
        grounding: SceneGrounding | None,
        given_ids: list[int] | None,
    ) -> DecodeEvent | None:
        """The event in the input frame with public ids; None for an object or edge that merging or grounding removed."""
        if event.type == "object":
            obj = self._scene_object(event.data["object"], scene, event.data["confidence"])
            if not merger.add(obj):
                return None
            if grounding is not None and (obj := grounding.object(obj)) is None:
                return None
            return DecodeEvent("object", {"object": obj.model_dump(mode="json")}, event.scene)
        if event.type == "relationship":
            binned = event.data["relationship"]
            subject, obj = binned.subject, binned.object
            if given_ids is not None:
                subject, obj = given_ids[subject], given_ids[obj]
            public = Relationship(subject=subject, predicate=binned.predicate, object=obj, confidence=event.data["confidence"])
            rel = merger.relationship(public)
            if rel is not None and grounding is not None:
                rel = grounding.relationship(rel)
            if rel is None:
                return None
            return DecodeEvent("relationship", {"relationship": rel.model_dump(mode="json")}, event.scene)
        return event

    def _scene_object(self, obj: BinnedObject, scene: PreparedScene, confidence: float) -> SceneObject:
        """A decoded box in metres, in the input frame."""
        return scene.wall_alignment.object_to_input(binned_object_to_scene(obj, scene.bin_origin, self.config.bins, confidence))

    def _decoded_objects(
        self, result: DecodeResult, scene: PreparedScene, options: GenerateOptions
    ) -> list[tuple[BinnedObject, SceneObject]]:
        """Each object of the first pass in its decoded form and in the input frame (the given ones as given)."""
        if options.objects is not None:
            return [(b, SceneObject(**o.model_dump() | {"yaw": wrap_yaw(o.yaw)})) for b, o in zip(result.objects, options.objects, strict=True)]
        return [(o, self._scene_object(o, scene, c)) for o, c in zip(result.objects, result.object_confidence, strict=True)]

    @staticmethod
    def _relationships(result: DecodeResult, given_ids: list[int] | None) -> list[Relationship]:
        """Decoded relationships with public object ids (the given objects' ids when the prompt held objects)."""
        relationships = []
        for rel, conf in zip(result.relationships, result.relationship_confidence, strict=True):
            public = binned_relationship_to_scene(rel, conf)
            if given_ids is not None:
                public = public.model_copy(update={"subject": given_ids[rel.subject], "object": given_ids[rel.object]})
            relationships.append(public)
        return relationships

    def _graph(
        self,
        objects: list[SceneObject],
        relationships: list[Relationship],
        options: GenerateOptions,
        request: dict,
        timings: dict,
        grounding: SceneGrounding | None = None,
    ) -> SceneGraph:
        # The grammar allows repeated edges and the decoder repeats objects; a graph holds each once.
        objects, relationships = merge_duplicates(objects, relationships, _merge_iou(options))
        timings = dict(timings)
        warnings = []
        if grounding is not None:
            objects, relationships = grounding.ground(objects, relationships)
            warnings = grounding.warnings()
            timings["ground"] = grounding.seconds * 1000
        inputs = request.get("inputs") or scan_inputs(request.get("point_cloud"), request.get("gaussians"))
        return SceneGraph(
            model=self.info,
            inputs=inputs,
            objects=objects,
            relationships=relationships,
            timings_ms=timings,
            warnings=warnings,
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
                graphs[event.scene] = event.data["graph"]
        return graphs


def _separate_pass(options: GenerateOptions) -> bool:
    """Whether the relationships get their own pass over the decoded objects (never in relation-only mode)."""
    return options.objects is None and options.relation_pass is RelationPass.SEPARATE


def _kept(
    decoded: list[tuple[BinnedObject, SceneObject]], options: GenerateOptions, grounding: SceneGrounding | None = None
) -> list[tuple[BinnedObject, SceneObject]]:
    """The decoded objects that merging and grounding keep, in decode order (what the graph and the stream hold)."""
    merger = DuplicateMerger(_merge_iou(options))
    return [
        (binned, public)
        for binned, public in decoded
        if merger.add(public) and (grounding is None or grounding.keeps(public))
    ]


def _grounding(scene: PreparedScene, options: GenerateOptions) -> SceneGrounding | None:
    """The scene's grounding (None when off); the given objects of relation-only mode are scored, never dropped."""
    if options.grounding is Grounding.OFF:
        return None
    grounding = SceneGrounding.from_prepared(
        scene,
        min_evidence=options.min_evidence,
        min_consistency=options.min_consistency,
        drop_objects=options.objects is None,
    )
    for given in options.objects or []:  # scored up front, so the streamed relationships get their consistency
        grounding.object(SceneObject(**given.model_dump() | {"yaw": wrap_yaw(given.yaw)}))
    return grounding


def _can_relate(options: GenerateOptions, result: DecodeResult, objects: list) -> bool:
    """A relationships pass needs two objects, room for a relationship and tokens left."""
    return len(objects) >= 2 and options.max_relationships > 0 and options.max_new_tokens > result.tokens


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


def _merge_iou(options: GenerateOptions) -> float | None:
    """Given objects (relation-only mode) are the user's and are never merged; repeated edges still are."""
    return None if options.objects is not None else options.merge_iou


def _stop_if_asked(should_stop: Callable[[], bool] | None) -> None:
    if should_stop is not None and should_stop():
        raise GenerationCancelled("generation cancelled")
