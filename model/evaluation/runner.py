"""Run a predictor over a dataset directory, score every scene, and write the results.

The predictor is a plain callable so the same loop serves the model (``ModelPredictor``),
stored predictions (``StoredPredictions``) and tests. A scene whose scan is missing for the
requested modality is skipped and counted; a scan that fails to read is recorded as an
error for that scene and the run goes on.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from tqdm import tqdm

from graphwrit3r.model.generation.merging import merge_duplicates
from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.options import GenerateOptions, GivenObject

from .config import ScoreConfig
from .grounding import filter_by_evidence
from .loaders import EvaluationDataError, SceneFiles, load_graph_json
from .metrics import SceneScores, ScoringError, score_scene, summarize, summarize_per_predicate
from .per_class import summarize_per_class


class EvalModality(StrEnum):
    """Which scan(s) the model sees: the rows of the paper's table."""

    PCD = "pcd"
    GAUSSIANS = "3dgs"
    BOTH = "both"


Predictor = Callable[[SceneFiles, EvalModality, GenerateOptions | None], SceneGraph]


class SceneSkipped(Exception):
    """A scene that cannot be run for a modality (e.g. no splat file); ``reason`` is a stable code."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def given_objects(gt: SceneGraph, base: GenerateOptions | None = None) -> GenerateOptions:
    """Relation-only decoding options: ``base`` with the ground-truth objects given to the model."""
    data = (base or GenerateOptions()).model_dump()
    data["objects"] = [
        GivenObject(id=o.id, label=o.label, center=o.center, size=o.size, yaw=o.yaw).model_dump() for o in gt.objects
    ]
    data["max_objects"] = max(data["max_objects"], len(gt.objects))
    return GenerateOptions.model_validate(data)


class ModelPredictor:
    """Reads the scene's scans with the package readers and runs ``GraphWriter.generate``."""

    def __init__(self, writer) -> None:
        self.writer = writer

    def __call__(self, scene: SceneFiles, modality: EvalModality, options: GenerateOptions | None) -> SceneGraph:
        from graphwrit3r.model.io import read_gaussians, read_point_cloud

        want_pcd = modality in (EvalModality.PCD, EvalModality.BOTH)
        want_splats = modality in (EvalModality.GAUSSIANS, EvalModality.BOTH)
        if want_pcd and scene.point_cloud is None:
            raise SceneSkipped("missing_point_cloud")
        if want_splats and scene.gaussians is None:
            raise SceneSkipped("missing_gaussians")
        cloud = read_point_cloud(scene.point_cloud) if want_pcd else None
        splats = read_gaussians(scene.gaussians) if want_splats else None
        return self.writer.generate(point_cloud=cloud, gaussians=splats, options=options)


class StoredPredictions:
    """Predictions already on disk: ``DIR/<modality>/NAME.json`` or else ``DIR/NAME.json``.

    ``NAME.pred.json`` (what an ``eval --out DIR`` run writes) is read too, so an earlier run's
    predictions can be scored again under another protocol without decoding again. Options that
    set ``merge_iou`` explicitly merge repeated objects in the stored graphs (in their stored
    order, as the model would have), to score a merge threshold without decoding again.
    """

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        if not self.directory.is_dir():
            raise EvaluationDataError("predictions_not_found", f"{directory} is not a directory")

    def __call__(self, scene: SceneFiles, modality: EvalModality, options: GenerateOptions | None) -> SceneGraph:
        for directory in (self.directory / str(modality), self.directory):
            for suffix in (".json", ".pred.json"):
                path = directory / f"{scene.name}{suffix}"
                if path.is_file():
                    return _merged(load_graph_json(path), options)
        raise SceneSkipped("missing_prediction")


def _merged(graph: SceneGraph, options: GenerateOptions | None) -> SceneGraph:
    if options is None or "merge_iou" not in options.model_fields_set:
        return graph
    objects, relationships = merge_duplicates(list(graph.objects), list(graph.relationships), options.merge_iou)
    return graph.model_copy(update={"objects": objects, "relationships": relationships})


@dataclass
class ModalityResult:
    """Scores of one modality over the dataset, plus what could not be scored and why."""

    scores: list[SceneScores] = field(default_factory=list)
    skipped: Counter = field(default_factory=Counter)
    errors: dict[str, dict] = field(default_factory=dict)

    def summary(self, config: ScoreConfig) -> dict[str, float]:
        return summarize(self.scores, config)

    def per_class(self, config: ScoreConfig) -> dict[str, dict[str, float | int | None]]:
        return summarize_per_class([s.per_class for s in self.scores], config.iou_thresholds)

    def per_predicate(self, config: ScoreConfig) -> dict[str, dict[str, float]]:
        return summarize_per_predicate(self.scores, config)


def evaluate(
    scenes: Sequence[SceneFiles],
    predictor: Predictor,
    modalities: Sequence[EvalModality],
    config: ScoreConfig | None = None,
    gt_objects: bool = False,
    out_dir: Path | None = None,
    progress: bool = True,
    base_options: GenerateOptions | None = None,
    evidence_filter: float | None = None,
) -> dict[str, ModalityResult]:
    """Predict and score every scene for every modality; write per-scene JSON under ``out_dir``.

    ``base_options`` are the decoding options of every scene (None: the model's defaults);
    ``gt_objects`` adds the scene's ground-truth objects to them (relation-only mode).
    ``evidence_filter`` also scores each prediction without its objects below that evidence,
    under the key ``filtered_key(modality, evidence_filter)``.
    """
    from graphwrit3r.model.io import ScanFormatError

    config = config or ScoreConfig()
    results = {str(m): ModalityResult() for m in modalities}
    if evidence_filter is not None:
        results |= {filtered_key(m, evidence_filter): ModalityResult() for m in modalities}
    bar = tqdm(total=len(scenes) * len(modalities), desc="eval", unit="scene", disable=not progress)
    try:
        for scene in scenes:
            gt = load_graph_json(scene.graph)
            options = given_objects(gt, base_options) if gt_objects else base_options
            for modality in modalities:
                result = results[str(modality)]
                bar.set_postfix_str(f"{modality} {scene.name}", refresh=False)
                try:
                    pred = predictor(scene, modality, options)
                except SceneSkipped as skip:
                    result.skipped[skip.reason] += 1
                    bar.update(1)
                    continue
                except (ScanFormatError, EvaluationDataError) as exc:
                    result.errors[scene.name] = {"code": exc.code, "message": exc.message}
                    bar.update(1)
                    continue
                try:
                    scores = score_scene(pred, gt, config)
                except ScoringError as exc:
                    result.errors[scene.name] = {"code": exc.code, "message": exc.message}
                    bar.update(1)
                    continue
                scores.scene_id = scene.name
                result.scores.append(scores)
                if evidence_filter is not None:
                    filtered = score_scene(filter_by_evidence(pred, evidence_filter), gt, config)
                    filtered.scene_id = scene.name
                    results[filtered_key(modality, evidence_filter)].scores.append(filtered)
                if out_dir is not None:
                    _write_scene(Path(out_dir) / str(modality), scene.name, pred, scores, config)
                bar.update(1)
    finally:
        bar.close()
    return results


def filtered_key(modality: EvalModality | str, min_evidence: float) -> str:
    """The results key of a modality scored with the evidence filter."""
    return f"{modality} evidence>={min_evidence:g}"


def _write_scene(directory: Path, name: str, pred: SceneGraph, scores: SceneScores, config: ScoreConfig) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / f"{name}.pred.json").write_text(pred.model_dump_json(indent=1), encoding="utf-8")
    (directory / f"{name}.scores.json").write_text(json.dumps(scores.to_dict(config), indent=1), encoding="utf-8")


def summary_document(results: dict[str, ModalityResult], config: ScoreConfig, extra: dict | None = None) -> dict:
    """The ``summary.json`` content: per modality its summary, scene count, skips and errors."""
    doc = {"config": config.to_dict(), **(extra or {}), "modalities": {}}
    for name, result in results.items():
        summary = result.summary(config)
        doc["modalities"][name] = {
            "summary": {k: (None if math.isnan(v) else v) for k, v in summary.items()},
            "per_class": result.per_class(config),
            "per_predicate": result.per_predicate(config),
            "scenes_scored": len(result.scores),
            "skipped": dict(result.skipped),
            "errors": result.errors,
        }
    return doc
