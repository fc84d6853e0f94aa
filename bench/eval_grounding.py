"""What grounding buys: detection precision and recall with and without the evidence filter,
the calibration of evidence, and the invented objects dropped on scans that are not rooms.

Runs the bundled model (or ``--model``) once per scan with grounding on and nothing dropped
(``min_evidence`` null), so every decoded object carries its evidence; the filter is then
applied at each threshold. Scans:

* perturbed test rooms: ``graphwrit3r.model.synth`` test rooms with scan artifacts
  (``scan_artifact_strength``, default 1.0: strays, outlier clusters, points under the floor,
  corridors through doors, unscanned walls, tilt, offsets);
* non-room scans: the points of one piece of furniture of a test room alone, and an outdoor
  blob (uneven ground with a few bushes and a rock, no walls).

Detection: a prediction is a true positive when Hungarian matching on 3D IoU, within the same
label, pairs it with a ground-truth object at IoU >= 0.25 (the eval's class-aware protocol,
with exact labels instead of the text embedder). An object decoded on a non-room scan is
*invented* unless it matches the one real object (IoU >= 0.25, any label).

    python bench/eval_grounding.py --rooms 8 --out /tmp/grounding   # decode and score
    python bench/eval_grounding.py --out /tmp/grounding --reuse       # score the stored graphs again
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import iou_matrix
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas import GenerateOptions, SceneGraph

THRESHOLDS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4)
BINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0001)
IOU = 0.25


def true_positives(pred: SceneGraph, gt: SceneGraph, same_label: bool = True) -> np.ndarray:
    """Per predicted object: matched to a ground-truth object at IoU >= 0.25."""
    flags = np.zeros(len(pred.objects), bool)
    if not pred.objects or not gt.objects:
        return flags
    iou = iou_matrix([Box.from_object(o) for o in gt.objects], [Box.from_object(o) for o in pred.objects])
    if same_label:
        iou = np.where(np.array([[g.label == p.label for p in pred.objects] for g in gt.objects]), iou, 0.0)
    rows, cols = linear_sum_assignment(-iou)
    for r, c in zip(rows, cols, strict=True):
        flags[c] = iou[r, c] >= IOU - 1e-12
    return flags


def outdoor_blob(seed: int) -> PointCloud:
    """Uneven ground (10 m x 10 m) with bushes and a rock: no floor plane, no walls."""
    rng = np.random.default_rng(seed)
    n = 40_000
    xy = rng.random((n, 2)) * 10.0
    z = 0.25 * np.sin(xy[:, 0] * 0.9) * np.cos(xy[:, 1] * 0.7) + 0.1 * rng.standard_normal(n) + 0.03 * xy[:, 0]
    parts = [np.c_[xy, z]]
    for _ in range(int(rng.integers(3, 7))):
        centre = np.r_[rng.random(2) * 10.0, rng.uniform(0.3, 1.2)]
        radius = rng.uniform(0.4, 1.2, 3)
        direction = rng.standard_normal((3000, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        parts.append(centre + direction * radius * rng.uniform(0.7, 1.0, (3000, 1)))
    xyz = np.concatenate(parts).astype(np.float32)
    xyz[:, 2] -= xyz[:, 2].min()
    rgb = np.clip(np.array([0.3, 0.5, 0.2]) + 0.15 * rng.standard_normal((len(xyz), 3)), 0, 1).astype(np.float32)
    return PointCloud(xyz=xyz, rgb=rgb)


def single_object(index: int) -> tuple[PointCloud, SceneGraph]:
    """The points of the largest piece of furniture of a test room, alone."""
    scene = generate_scene(scene_seed("test", 100 + index), SynthConfig(make_gaussians=False))
    structure = {"floor", "wall", "ceiling", "door", "window"}
    candidates = [o for o in scene.graph.objects if o.label not in structure]
    target = max(candidates, key=lambda o: o.size[0] * o.size[1] * o.size[2])
    keep = scene.point_object_ids == target.id
    cloud = scene.point_cloud
    gt = SceneGraph(id=f"object-{index}", objects=[target])
    return PointCloud(xyz=cloud.xyz[keep], rgb=cloud.rgb[keep]), gt


def scans(rooms: int, objects: int, blobs: int, strength: float):
    """(name, kind, point cloud, ground truth) of every scan of the run."""
    config = replace(SynthConfig(make_gaussians=False), scan_artifact_strength=strength)
    for i in range(objects):
        cloud, gt = single_object(i)
        yield gt.id, "object", cloud, gt
    for i in range(blobs):
        yield f"outdoor-{i}", "outdoor", outdoor_blob(i), SceneGraph(id=f"outdoor-{i}")
    for i in range(rooms):
        scene = generate_scene(scene_seed("test", i), config)
        yield scene.name, "room", scene.point_cloud, scene.graph


def decode(args) -> None:
    from graphwrit3r.model import GraphWriter

    writer = GraphWriter.from_pretrained(args.model)
    options = GenerateOptions(min_evidence=None, max_new_tokens=args.max_new_tokens)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, kind, cloud, gt in scans(args.rooms, args.objects, args.blobs, args.strength):
        if (args.out / f"{name}.json").is_file():
            continue  # decoded by an earlier run into the same --out
        started = time.perf_counter()
        pred = writer.generate(point_cloud=cloud, options=options)
        record = {"kind": kind, "gt": gt.model_dump(mode="json"), "pred": pred.model_dump(mode="json")}
        (args.out / f"{name}.json").write_text(json.dumps(record), encoding="utf-8")
        print(f"{name}: {len(pred.objects)} objects, {time.perf_counter() - started:.1f} s, warnings "
              f"{[w.code for w in pred.warnings]}", flush=True)


def _scan(name: str, kind: str, strength: float) -> PointCloud:
    """The scan a stored graph was decoded from, regenerated from its name."""
    index = int(name.rsplit("-", 1)[1])
    if kind == "room":
        config = replace(SynthConfig(make_gaussians=False), scan_artifact_strength=strength)
        return generate_scene(scene_seed("test", index), config).point_cloud
    return single_object(index)[0] if kind == "object" else outdoor_blob(index)


def report(directory: Path, strength: float) -> dict:
    """Scores of the stored graphs, with evidence and warnings measured again on the regenerated scans
    (so a change to the evidence measures is scored without decoding again)."""
    rooms, others = [], []
    for path in sorted(p for p in directory.glob("*.json") if p.name != "report.json"):
        record = json.loads(path.read_text(encoding="utf-8"))
        pred, gt = SceneGraph.model_validate(record["pred"]), SceneGraph.model_validate(record["gt"])
        grounding = SceneGrounding.from_samples(_scan(path.stem, record["kind"], strength).xyz)
        evidence = np.array([grounding.measure(o).evidence for o in pred.objects], float)
        if record["kind"] == "room":
            rooms.append((evidence, true_positives(pred, gt), len(gt.objects)))
        else:
            real = true_positives(pred, gt, same_label=False)
            shell = np.array([grounding._shell_without_room(o) for o in pred.objects], bool)
            evidence = np.where(shell, 0.0, evidence)  # what the writer drops as an invented room shell
            others.append((record["kind"], evidence[~real], [w.code for w in grounding.warnings()], path.stem))
    out: dict = {"rooms": len(rooms), "filter": [], "calibration": [], "non_room": []}
    n_gt = sum(g for _, _, g in rooms)
    all_ev = np.concatenate([e for e, _, _ in rooms]) if rooms else np.zeros(0)
    all_tp = np.concatenate([t for _, t, _ in rooms]) if rooms else np.zeros(0, bool)
    for t in (None, *THRESHOLDS):
        keep = np.ones(len(all_ev), bool) if t is None else all_ev >= t
        tp = int(all_tp[keep].sum())
        precision = tp / max(int(keep.sum()), 1)
        recall = tp / max(n_gt, 1)
        f1 = np.mean([2 * t_[(e >= (t or 0))].sum() / max(int((e >= (t or 0)).sum()) + g, 1) for e, t_, g in rooms])
        out["filter"].append({"min_evidence": t, "kept": int(keep.sum()), "precision": precision, "recall": recall,
                              "f1": float(f1)})
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        in_bin = (all_ev >= lo) & (all_ev < hi)
        out["calibration"].append({"bin": f"{lo:.1f}-{min(hi, 1.0):.1f}", "objects": int(in_bin.sum()),
                                   "tp_share": float(all_tp[in_bin].mean()) if in_bin.any() else None})
    for kind, evidence, warnings, name in others:
        out["non_room"].append({"scan": name, "kind": kind, "invented": int(len(evidence)), "warnings": warnings,
                                **{f"dropped@{t:g}": int((evidence < t).sum()) for t in THRESHOLDS}})
    return out


def print_report(out: dict) -> None:
    print(f"\nperturbed rooms: {out['rooms']}")
    print(f"{'min_evidence':>12} {'kept':>5} {'precision':>9} {'recall':>7} {'F1':>6}")
    for row in out["filter"]:
        t = "off" if row["min_evidence"] is None else f"{row['min_evidence']:g}"
        print(f"{t:>12} {row['kept']:>5} {100 * row['precision']:>9.1f} {100 * row['recall']:>7.1f} {100 * row['f1']:>6.1f}")
    print("\ncalibration (evidence bin, predicted objects, share true positive @0.25)")
    for row in out["calibration"]:
        share = "-" if row["tp_share"] is None else f"{100 * row['tp_share']:.1f}"
        print(f"{row['bin']:>8} {row['objects']:>5} {share:>6}")
    print("\nnon-room scans (invented objects dropped at each min_evidence)")
    for row in out["non_room"]:
        drops = " ".join(f"{k}={v}" for k, v in row.items() if k.startswith("dropped@"))
        print(f"{row['scan']:>10} {row['kind']:>8} invented={row['invented']:>3} warnings={row['warnings']} {drops}")
    total = sum(r["invented"] for r in out["non_room"])
    for t in THRESHOLDS:
        dropped = sum(r[f"dropped@{t:g}"] for r in out["non_room"])
        print(f"  min_evidence {t:g}: {dropped}/{total} invented dropped ({100 * dropped / max(total, 1):.0f} %)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--model", type=Path, default=None)
    parser.add_argument("--rooms", type=int, default=8)
    parser.add_argument("--objects", type=int, default=2)
    parser.add_argument("--blobs", type=int, default=2)
    parser.add_argument("--strength", type=float, default=1.0)
    parser.add_argument("--max-new-tokens", type=int, default=2000)
    parser.add_argument("--reuse", action="store_true", help="score the graphs stored in --out without decoding")
    args = parser.parse_args()
    if not args.reuse:
        decode(args)
    out = report(args.out, args.strength)
    print_report(out)
    (args.out / "report.json").write_text(json.dumps(out, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
