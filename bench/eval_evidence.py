"""The evidence filter on an earlier eval run, measured again with the current evidence formula.

Why: a change to ``model/grounding/evidence.py`` should be judged on real decodes, and decoding is
the slow part. ``graphwrit3r eval --out DIR`` stores every prediction (``DIR/<modality>/NAME.pred.json``)
and, per prediction, whether it is a true positive at IoU 0.25 (``NAME.scores.json``, ``pred_hits``).
This script measures each stored prediction's evidence again on the scene's raw scan (2.5 cm cells,
as ``SceneGrounding.from_samples``) and prints, pooled over the scenes:

* precision, recall and F1@0.25 with no filter and at each ``--thresholds`` (the stored hits: a
  dropped true positive does not free its ground truth for another prediction, so this is the
  same detection the eval scored, filtered);
* the calibration table (share of true positives per evidence bin);
* per label, the true and false positives the default filter keeps and drops: where the
  precision left over comes from;
* how far the evidence measured here is from the one stored (the writer measures on its own
  grid, so a few hundredths on average).

    python bench/eval_evidence.py --run OUT --data DATA [--modality pcd 3dgs both]
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from graphwrit3r.model.evaluation.loaders import discover_scenes, load_graph_json, read_json
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.io.read import read_scan
from graphwrit3r.schemas.options import DEFAULT_MIN_EVIDENCE

THRESHOLDS = (0.3, 0.4, 0.5, 0.6, 0.7)
BINS = np.linspace(0.0, 1.0, 11)


def measured(run: Path, data: Path, modality: str) -> tuple[list[dict], int, np.ndarray]:
    """One row per stored prediction (label, evidence now, evidence stored, hit), ground-truth count."""
    rows, n_gt = [], 0
    for scene in discover_scenes(data):
        scores_path = run / modality / f"{scene.name}.scores.json"
        if not scores_path.is_file():
            continue
        scores = read_json(scores_path)
        pred = load_graph_json(run / modality / f"{scene.name}.pred.json")
        scans = {"pcd": [scene.point_cloud], "3dgs": [scene.gaussians], "both": [scene.point_cloud, scene.gaussians]}[modality]
        xyz = np.concatenate([read_scan(path).xyz for path in scans if path is not None])
        grounding = SceneGrounding.from_samples(xyz)
        for obj, hit, stored in zip(pred.objects, scores["pred_hits"], scores["pred_evidence"], strict=True):
            rows.append({"label": obj.label, "evidence": grounding.measure(obj).evidence, "stored": stored, "hit": bool(hit)})
        n_gt += scores["num_gt_objects"]
    return rows, n_gt, np.array([r["evidence"] for r in rows])


def detection(hits: np.ndarray, kept: np.ndarray, n_gt: int) -> str:
    tp = int(hits[kept].sum())
    precision, recall = tp / max(int(kept.sum()), 1), tp / max(n_gt, 1)
    return (f"kept {int(kept.sum()):>4}  P {100 * precision:5.1f}  R {100 * recall:5.1f}  "
            f"F1 {200 * tp / max(int(kept.sum()) + n_gt, 1):5.1f}")


def report(rows: list[dict], n_gt: int, evidence: np.ndarray, thresholds: tuple[float, ...]) -> str:
    hits = np.array([r["hit"] for r in rows], bool)
    stored = np.array([np.nan if r["stored"] is None else r["stored"] for r in rows], float)
    lines = [f"predictions {len(rows)}, ground truth {n_gt}, |evidence - stored| mean {np.nanmean(np.abs(evidence - stored)):.3f}",
             f"  no filter          {detection(hits, np.ones_like(hits), n_gt)}"]
    lines += [f"  min_evidence {t:<5g} {detection(hits, evidence >= t, n_gt)}" for t in thresholds]
    lines.append("  calibration (evidence bin: predictions, % true positive)")
    cells = []
    for k, (lo, hi) in enumerate(zip(BINS[:-1], BINS[1:], strict=True)):
        in_bin = (evidence >= lo) & ((evidence < hi) | (k == len(BINS) - 2))
        share = f"{100 * hits[in_bin].mean():.0f}" if in_bin.any() else "-"
        cells.append(f"{lo:.1f}-{hi:.1f}: {int(in_bin.sum())}, {share}")
    lines.append("    " + " | ".join(cells))
    kept = evidence >= DEFAULT_MIN_EVIDENCE
    counts = Counter((r["label"], bool(k), r["hit"]) for r, k in zip(rows, kept, strict=True))
    labels = sorted({r["label"] for r in rows}, key=lambda label: -counts[(label, True, False)])
    lines.append(f"  per label at min_evidence {DEFAULT_MIN_EVIDENCE:g} (kept TP / kept FP / dropped TP / dropped FP)")
    lines.append("    " + ", ".join(
        f"{label} {counts[(label, True, True)]}/{counts[(label, True, False)]}/{counts[(label, False, True)]}/{counts[(label, False, False)]}"
        for label in labels))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True, help="an earlier 'graphwrit3r eval --out' folder")
    parser.add_argument("--data", type=Path, required=True, help="the dataset that run scored (the scans)")
    parser.add_argument("--modality", nargs="+", default=["pcd"], choices=["pcd", "3dgs", "both"])
    parser.add_argument("--thresholds", type=float, nargs="+", default=list(THRESHOLDS))
    args = parser.parse_args(argv)
    for modality in args.modality:
        rows, n_gt, evidence = measured(args.run, args.data, modality)
        if not rows:
            print(f"{modality}: no stored predictions under {args.run / modality}")
            continue
        print(f"{modality}: {report(rows, n_gt, evidence, tuple(args.thresholds))}\n")


if __name__ == "__main__":
    main()
