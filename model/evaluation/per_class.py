"""Per-class detection numbers: which object classes a model finds, over-writes, or misplaces.

Why: one F1 over all objects hides the usual failure of a weak scene-graph model, which
places floors and walls well and writes furniture from its prior (many chairs, no beds).
Per class ``c`` (each label mapped to its top-1 vocabulary class, as the metrics do):

* ``gt`` / ``pred``: ground-truth objects and predictions of class ``c``;
* ``tp@t``: Hungarian matches at IoU >= t between the ``c`` ground truth and the ``c``
  predictions (summed over classes this is exactly the class-aware detection TP);
* ``recall@t = tp / gt`` and ``precision@t = tp / pred``, pooled over scenes;
* ``median_center_distance``: over ground-truth objects of ``c``, the median distance from
  its centre to the nearest ``c`` prediction in the same scene (a ground-truth object with
  no ``c`` prediction in its scene counts as infinitely far; ``None`` when more than half do).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import center_distances

from .matching import detection_true_positives
from .table import format_percent


@dataclass
class ClassCounts:
    """What one scene contributes to the numbers of one class."""

    gt: int = 0
    pred: int = 0
    true_positives: dict[float, int] = field(default_factory=dict)
    center_distances: list[float] = field(default_factory=list)  # one per ground-truth object

    def to_dict(self) -> dict:
        return {
            "gt": self.gt,
            "pred": self.pred,
            "true_positives": {f"{t:g}": v for t, v in self.true_positives.items()},
            "center_distances": [None if math.isinf(d) else d for d in self.center_distances],
        }

    @classmethod
    def from_dict(cls, data: dict) -> ClassCounts:
        return cls(
            gt=int(data["gt"]),
            pred=int(data["pred"]),
            true_positives={float(t): int(v) for t, v in data.get("true_positives", {}).items()},
            center_distances=[math.inf if d is None else float(d) for d in data.get("center_distances", [])],
        )


def scene_class_counts(
    iou: np.ndarray,
    gt_boxes: Sequence[Box],
    pred_boxes: Sequence[Box],
    gt_class: np.ndarray,
    pred_class: np.ndarray,
    vocabulary: Sequence[str],
    thresholds: Sequence[float],
) -> dict[str, ClassCounts]:
    """Counts of one scene for every class that occurs in its ground truth or its predictions."""
    counts: dict[str, ClassCounts] = {}
    distances = center_distances(list(gt_boxes), list(pred_boxes))
    for c in sorted(set(gt_class.tolist()) | set(pred_class.tolist())):
        rows = np.nonzero(gt_class == c)[0]
        cols = np.nonzero(pred_class == c)[0]
        sub = iou[np.ix_(rows, cols)]
        nearest = distances[np.ix_(rows, cols)].min(axis=1) if len(cols) else np.full(len(rows), math.inf)
        counts[vocabulary[c]] = ClassCounts(
            gt=len(rows),
            pred=len(cols),
            true_positives={t: detection_true_positives(sub, t) for t in thresholds},
            center_distances=[float(d) for d in nearest],
        )
    return counts


def summarize_per_class(
    per_scene: Sequence[dict[str, ClassCounts]], thresholds: Sequence[float]
) -> dict[str, dict[str, float | int | None]]:
    """Pool per-scene counts into one row per class, most frequent ground-truth class first."""
    pooled: dict[str, ClassCounts] = {}
    for scene in per_scene:
        for name, counts in scene.items():
            total = pooled.setdefault(name, ClassCounts(true_positives={t: 0 for t in thresholds}))
            total.gt += counts.gt
            total.pred += counts.pred
            for t in thresholds:
                total.true_positives[t] += counts.true_positives.get(t, 0)
            total.center_distances.extend(counts.center_distances)
    rows: dict[str, dict[str, float | int | None]] = {}
    for name in sorted(pooled, key=lambda n: (-pooled[n].gt, -pooled[n].pred, n)):
        total = pooled[name]
        row: dict[str, float | int | None] = {"gt": total.gt, "pred": total.pred}
        for t in thresholds:
            tp = total.true_positives[t]
            row[f"recall@{t:g}"] = tp / total.gt if total.gt else None
            row[f"precision@{t:g}"] = tp / total.pred if total.pred else None
        median = float(np.median(total.center_distances)) if total.center_distances else math.inf
        row["median_center_distance"] = None if math.isinf(median) else median
        rows[name] = row
    return rows


def format_per_class_table(rows: dict[str, dict[str, float | int | None]], threshold: float = 0.25) -> str:
    """Text table of :func:`summarize_per_class` at one IoU threshold (recall/precision in percent)."""

    width = max([len("Class"), *(len(n) for n in rows)])
    t = f"{threshold:g}"
    lines = [
        f"{'Class':<{width}} | {'GT':>5} {'Pred':>5} | {'R@' + t:>7} {'P@' + t:>7} | {'Dist m':>7}",
        "-" * width + "-+-" + "-" * 11 + "-+-" + "-" * 15 + "-+-" + "-" * 7,
    ]
    for name, row in rows.items():
        dist = row["median_center_distance"]
        lines.append(
            f"{name:<{width}} | {row['gt']:>5} {row['pred']:>5} | "
            f"{format_percent(row.get(f'recall@{t}')):>7} {format_percent(row.get(f'precision@{t}')):>7} | "
            f"{'-' if dist is None else f'{dist:.2f}':>7}"
        )
    return "\n".join(lines)
