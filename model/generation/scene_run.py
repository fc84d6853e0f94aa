"""One scene on its way through the writer: the request as handed in, then what each stage adds.

Why one carrier (as Pointcept's ``Point`` carries a point set through its encoder): every stage
needs several of a scene's parts at once (its voxels, grounding, merger, the ids its prompt
holds); carried together, a batch is a list of scenes instead of parallel lists. And a scene
decides once, as each element is decoded, whether merging and grounding keep it, so the stream
and the final graph hold the same elements without merging the graph again.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import torch

from graphwrit3r.model.generation.decoding import DecodeResult
from graphwrit3r.model.generation.merging import DuplicateMerger
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.io.types import GaussianSplat, PointCloud, scan_input
from graphwrit3r.model.language.codec import binned_object_to_scene
from graphwrit3r.model.preprocess.scene import PreparedScene
from graphwrit3r.schemas import (
    BinnedObject,
    BinnedRelationship,
    BinRanges,
    BoxFit,
    GenerateOptions,
    Grounding,
    Relationship,
    ScanInput,
    SceneObject,
    wrap_yaw,
)


def scan_inputs(point_cloud: PointCloud | None, gaussians: GaussianSplat | None) -> list[ScanInput]:
    """Describe the uploaded scans from their reader reports (or their sizes when unread)."""
    return [scan_input(scan) for scan in (point_cloud, gaussians) if scan is not None]


@dataclass(frozen=True)
class SceneRequest:
    """One scan as a caller hands it to the writer, its options validated (once, in :meth:`of`)."""

    point_cloud: PointCloud | None = None
    gaussians: GaussianSplat | None = None
    options: GenerateOptions = field(default_factory=GenerateOptions)
    inputs: list[ScanInput] | None = None

    @classmethod
    def of(cls, request: SceneRequest | Mapping[str, Any]) -> SceneRequest:
        """The writer's edge: a request mapping (``point_cloud``, ``gaussians``, ``options``, ``inputs``) typed.

        Options that arrive as a ``GenerateOptions`` were validated where they entered (the route, the
        CLI) and are taken as they are; a dict from a Python caller is validated here.
        """
        if isinstance(request, SceneRequest):
            return request
        options = request.get("options")
        if not isinstance(options, GenerateOptions):
            options = GenerateOptions.model_validate(options or {})
        return cls(
            point_cloud=request.get("point_cloud"),
            gaussians=request.get("gaussians"),
            options=options,
            inputs=request.get("inputs"),
        )

    def scan_inputs(self) -> list[ScanInput]:
        """What the graph reports about its inputs: the caller's description, or the scans' own."""
        return self.inputs or scan_inputs(self.point_cloud, self.gaussians)


def given_scene_object(given) -> SceneObject:
    """A caller's object (relation-only mode) as the graph holds it: as given, its yaw wrapped."""
    return SceneObject(**given.model_dump() | {"yaw": wrap_yaw(given.yaw)})


@dataclass
class SceneRun:
    """A scene being described: prepared scan, grounding and merger, then the kept elements.

    ``objects`` and ``relationships`` are what the graph will hold, in decode order; ``kept`` pairs
    each kept object with its decoded (binned) form for the relationships pass's prompt.
    """

    request: SceneRequest
    prepared: PreparedScene
    bins: BinRanges
    grounding: SceneGrounding | None
    merger: DuplicateMerger
    scan_tokens: torch.Tensor | None = None  # projected, [T, H]: every pass's prompt starts from them
    given_ids: list[int] | None = None  # public ids of the objects the current pass's prompt holds
    result: DecodeResult | None = None
    kept: list[tuple[BinnedObject, SceneObject]] = field(default_factory=list)
    objects: list[SceneObject] = field(default_factory=list)
    relationships: list[Relationship] = field(default_factory=list)
    decodes_objects: bool = True  # whether the current pass writes objects (not when its prompt holds them)
    _pass_objects: int = 0  # elements of the current pass seen so far
    _pass_relationships: int = 0

    @classmethod
    def start(cls, request: SceneRequest, prepared: PreparedScene, bins: BinRanges) -> SceneRun:
        """The scene before decoding: its grounding and merger, and in relation-only mode its given objects."""
        options = request.options
        # Given objects (relation-only mode) are the user's and are never merged; repeated edges still are.
        merger = DuplicateMerger(None if options.objects is not None else options.merge_iou)
        grounding = None
        if options.grounding is not Grounding.OFF:
            grounding = SceneGrounding.from_prepared(
                prepared,
                min_evidence=options.min_evidence,
                non_room_min_evidence=options.non_room_min_evidence,
                min_consistency=options.min_consistency,
                drop_objects=options.objects is None,
                fit_boxes=options.box_fit is BoxFit.SCAN and options.objects is None,  # given boxes are the caller's
            )
        run = cls(request, prepared, bins, grounding, merger)
        if options.objects is not None:
            # scored up front (never dropped), so the streamed relationships get their consistency
            given = [given_scene_object(o) for o in options.objects]
            run.objects = [o if grounding is None else grounding.object(o) for o in given]
            run.given_ids = [o.id for o in options.objects]
            run.decodes_objects = False
        return run

    @property
    def options(self) -> GenerateOptions:
        return self.request.options

    def start_pass(self, given_ids: list[int] | None, decodes_objects: bool) -> None:
        """A new decode pass over this scene; ``given_ids`` name the objects its prompt holds, in order."""
        self.given_ids = given_ids
        self.decodes_objects = decodes_objects
        self._pass_objects = self._pass_relationships = 0

    def object_decoded(self, binned: BinnedObject, confidence: float) -> SceneObject | None:
        """The next decoded object in the input frame, with its evidence; None when merged or dropped."""
        self._pass_objects += 1
        obj = self.prepared.wall_alignment.object_to_input(
            binned_object_to_scene(binned, self.prepared.bin_origin, self.bins, confidence)
        )
        if not self.merger.add(obj):
            return None
        if self.grounding is not None and (obj := self.grounding.object(obj)) is None:
            return None
        self.kept.append((binned, obj))
        self.objects.append(obj)
        return obj

    def relationship_decoded(self, rel: BinnedRelationship, confidence: float) -> Relationship | None:
        """The next decoded edge with public ids, its consistency; None when merging or grounding removed it."""
        self._pass_relationships += 1
        subject, obj = rel.subject, rel.object
        if self.given_ids is not None:
            subject, obj = self.given_ids[subject], self.given_ids[obj]
        public = Relationship(subject=subject, predicate=rel.predicate, object=obj, confidence=confidence)
        kept = self.merger.relationship(public)
        if kept is not None and self.grounding is not None:
            kept = self.grounding.relationship(kept)
        if kept is not None:
            self.relationships.append(kept)
        return kept

    def pass_ended(self, result: DecodeResult) -> None:
        """Take in whatever of the pass's result no event announced (a decoder may report only at the end)."""
        if self.decodes_objects:
            for binned, conf in list(zip(result.objects, result.object_confidence, strict=True))[self._pass_objects :]:
                self.object_decoded(binned, conf)
        edges = list(zip(result.relationships, result.relationship_confidence, strict=True))
        for rel, conf in edges[self._pass_relationships :]:
            self.relationship_decoded(rel, conf)
