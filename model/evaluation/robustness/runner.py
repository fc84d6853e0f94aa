"""Decode and score every (condition, room, modality) of the robustness benchmark.

Each condition is reported against the clean rooms of the same run: F1@0.25 and triplet R@50
with their drop, and the size the model gives furniture. ``size_ratio`` is the median over
matched furniture pairs of (predicted / true volume)^(1/3), so 1.0 is a model that measures;
``returned_scale`` is the scale the predicted furniture came back at relative to the clean rooms
(``furniture_scale * size_ratio / clean size_ratio``): a model that writes each class's
template returns 1.0 whatever the furniture's true size.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from graphwrit3r.model.evaluation.config import ScoreConfig
from graphwrit3r.model.evaluation.matching import match_objects
from graphwrit3r.model.evaluation.metrics import SceneScores, score_scene, summarize
from graphwrit3r.model.evaluation.runner import EvalModality
from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import iou_matrix
from graphwrit3r.model.synth import SynthConfig, SyntheticScene, generate_scene, scene_seed
from graphwrit3r.model.synth.parts import Kind
from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.options import GenerateOptions

from .conditions import Condition, ConditionUnavailable

F1_KEY = "f1@0.25"
TRIPLET_KEY = "triplet_r@50"
CLEAN = "clean"

# (point cloud or None, splats or None, options) -> graph
Decoder = Callable[..., SceneGraph]


@dataclass
class ConditionResult:
    """One condition under one modality: per-room scores, furniture size ratios, and what failed."""

    scores: list[SceneScores] = field(default_factory=list)
    size_ratios: list[float] = field(default_factory=list)
    seconds: float = 0.0
    unavailable: str | None = None
    errors: dict[str, str] = field(default_factory=dict)

    def summary(self, config: ScoreConfig) -> dict[str, float]:
        return summarize(self.scores, config) if self.scores else {}

    @property
    def size_ratio(self) -> float:
        return float(np.median(self.size_ratios)) if self.size_ratios else math.nan


def benchmark_rooms(count: int, config: SynthConfig, first: int = 0) -> list[tuple[int, SyntheticScene]]:
    """The test split's rooms ``first .. first + count - 1``, with their seeds."""
    seeds = [scene_seed("test", first + i) for i in range(count)]
    return [(seed, generate_scene(seed, config)) for seed in seeds]


def furniture_size_ratios(pred: SceneGraph, scene: SyntheticScene, config: ScoreConfig) -> list[float]:
    """(predicted / true volume)^(1/3) of every furniture object matched to a prediction."""
    gt_boxes = [Box.from_object(o) for o in scene.graph.objects]
    pred_boxes = [Box.from_object(o) for o in pred.objects]
    matching = match_objects(iou_matrix(gt_boxes, pred_boxes), gt_boxes, pred_boxes, config.max_center_distance)
    ratios = []
    for g, p in enumerate(matching.gt_to_pred):
        if p < 0 or scene.objects[g].kind is not Kind.FURNITURE:
            continue
        ratios.append((pred_boxes[p].volume / max(gt_boxes[g].volume, 1e-12)) ** (1 / 3))
    return ratios


def run_condition(
    condition: Condition,
    rooms: Sequence[tuple[int, SyntheticScene]],
    modality: EvalModality,
    decode: Decoder,
    generator_config: SynthConfig,
    score_config: ScoreConfig,
    options: GenerateOptions | None = None,
) -> ConditionResult:
    """Perturb, decode and score every room; a condition this checkout cannot build is marked unavailable."""
    result = ConditionResult()
    started = time.perf_counter()
    for seed, clean in rooms:
        try:
            scene = condition.perturb(clean, seed, generator_config)
        except ConditionUnavailable as exc:
            result.unavailable = exc.reason
            return result
        cloud = scene.point_cloud if modality in (EvalModality.PCD, EvalModality.BOTH) else None
        splats = scene.gaussians if modality in (EvalModality.GAUSSIANS, EvalModality.BOTH) else None
        pred = decode(point_cloud=cloud, gaussians=splats, options=options)
        scores = score_scene(pred, scene.graph, score_config)
        scores.scene_id = scene.name
        result.scores.append(scores)
        result.size_ratios.extend(furniture_size_ratios(pred, scene, score_config))
    result.seconds = time.perf_counter() - started
    return result


def report_rows(
    results: dict[str, ConditionResult], conditions: Sequence[Condition], config: ScoreConfig
) -> list[dict]:
    """One row per condition: its scores, their change against clean, and the furniture sizes."""
    clean = results.get(CLEAN)
    clean_summary = clean.summary(config) if clean is not None else {}
    clean_ratio = clean.size_ratio if clean is not None else math.nan
    rows = []
    for condition in conditions:
        result = results[condition.name]
        row: dict = {"condition": condition.name, "description": condition.description}
        if result.unavailable is not None:
            rows.append(row | {"unavailable": result.unavailable})
            continue
        summary = result.summary(config)
        row |= {
            "rooms": len(result.scores),
            F1_KEY: summary.get(F1_KEY, math.nan),
            TRIPLET_KEY: summary.get(TRIPLET_KEY, math.nan),
            "label_acc": summary.get("label_acc", math.nan),
            "f1_drop": clean_summary.get(F1_KEY, math.nan) - summary.get(F1_KEY, math.nan),
            "triplet_drop": clean_summary.get(TRIPLET_KEY, math.nan) - summary.get(TRIPLET_KEY, math.nan),
            "size_ratio": result.size_ratio,
            "furniture_pairs": len(result.size_ratios),
            "seconds": result.seconds,
        }
        if condition.furniture_scale is not None:
            row["furniture_scale"] = condition.furniture_scale
            row["returned_scale"] = condition.furniture_scale * result.size_ratio / clean_ratio
        rows.append(row)
    return rows


def format_rows(rows: Sequence[dict]) -> str:
    """The report as a fixed-width table (NaN where nothing could be measured)."""
    header = f"{'condition':<16} {'F1@.25':>7} {'dF1':>7} {'R@50':>6} {'dR@50':>7} {'size':>6} {'scale':>6}"
    lines = [header, "-" * len(header)]
    for row in rows:
        if "unavailable" in row:
            lines.append(f"{row['condition']:<16} skipped: {row['unavailable']}")
            continue
        scale = f"{row['returned_scale']:6.3f}" if "returned_scale" in row else f"{'':>6}"
        lines.append(
            f"{row['condition']:<16} {row[F1_KEY]:7.3f} {-row['f1_drop']:+7.3f} {row[TRIPLET_KEY]:6.3f}"
            f" {-row['triplet_drop']:+7.3f} {row['size_ratio']:6.3f} {scale}"
        )
    return "\n".join(lines)


def json_ready(value):
    """NaN and infinity as null, recursively (JSON has neither)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    return value
