"""What the grounding filter does to detection: precision and recall with and without it, and calibration.

The model decodes once with every object kept and annotated (``min_evidence`` null); the filter
is applied here, so the same decoded objects are scored both ways. Calibration bins the
predictions by evidence and reports the share of true positives per bin (at the first IoU
threshold): evidence is useful when that share rises with it, and the default threshold is
read off the table instead of guessed.
"""

from __future__ import annotations

from collections.abc import Sequence

from graphwrit3r.schemas.graph import SceneGraph

from .metrics import SceneScores
from .table import format_percent

CALIBRATION_BINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


def filter_by_evidence(graph: SceneGraph, min_evidence: float) -> SceneGraph:
    """``graph`` without objects whose evidence is below ``min_evidence`` (and their relationships).

    Objects without evidence (grounding off) are kept.
    """
    kept = [o for o in graph.objects if o.evidence is None or o.evidence >= min_evidence]
    ids = {o.id for o in kept}
    edges = [r for r in graph.relationships if r.subject in ids and r.object in ids]
    return graph.model_copy(update={"objects": kept, "relationships": edges})


def detection_counts(scores: Sequence[SceneScores], threshold: float) -> dict[str, float]:
    """Pooled precision and recall at IoU ``threshold``: true positives over predictions / ground truth."""
    tp = sum(s.true_positives.get(threshold, 0) for s in scores)
    n_pred = sum(s.num_pred_objects for s in scores)
    n_gt = sum(s.num_gt_objects for s in scores)
    return {
        "predictions": n_pred,
        "ground_truth": n_gt,
        "true_positives": tp,
        "precision": tp / n_pred if n_pred else float("nan"),
        "recall": tp / n_gt if n_gt else float("nan"),
    }


def calibration(scores: Sequence[SceneScores], bins: Sequence[float] = CALIBRATION_BINS) -> list[dict]:
    """Per evidence bin [lo, hi) (the last one closed): predictions and the share that are true positives."""
    pairs = [(e, h) for s in scores for e, h in zip(s.pred_evidence, s.pred_hits, strict=True) if e is not None]
    rows = []
    for k, (lo, hi) in enumerate(zip(bins[:-1], bins[1:], strict=True)):
        last = k == len(bins) - 2
        hits = [h for e, h in pairs if lo <= e < hi or (last and e == hi)]
        rows.append({"bin": (lo, hi), "predictions": len(hits), "true_positive_share": sum(hits) / len(hits) if hits else None})
    return rows


def format_grounding(rows: dict[str, dict[str, float]], calibration_rows: list[dict]) -> str:
    """The filter table (one row per setting) and the calibration table, as text."""
    lines = [f"{'Objects':<24} {'pred':>6} {'TP':>6} {'P':>6} {'R':>6} {'F1@.25':>7}"]
    for name, row in rows.items():
        lines.append(
            f"{name:<24} {row['predictions']:>6} {row['true_positives']:>6} {format_percent(row['precision']):>6}"
            f" {format_percent(row['recall']):>6} {format_percent(row.get('f1')):>7}"
        )
    lines += ["", f"{'evidence':<10} {'pred':>6} {'TP share':>9}"]
    for row in calibration_rows:
        lo, hi = row["bin"]
        lines.append(f"{lo:.1f}-{hi:.1f}    {row['predictions']:>6} {format_percent(row['true_positive_share']):>9}")
    return "\n".join(lines)
