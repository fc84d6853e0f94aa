"""What grounding buys: detection precision and recall with and without the evidence filter,
the calibration of evidence, and the invented objects dropped on scans that are not rooms.

Runs the bundled model (or ``--model``) once per scan with grounding on and nothing dropped
(``min_evidence`` null), so every decoded object carries its evidence; the filter is then
applied at each threshold. Scans:

* perturbed test rooms: ``graphwrit3r.model.synth`` test rooms with scan artifacts
  (``scan_artifact_strength``, default 1.0: strays, outlier clusters, points under the floor,
  corridors through doors, unscanned walls, tilt, offsets);
* non-room scans: the points of one piece of furniture of a test room alone (with and without
  the floor round it), outdoor ground with bushes, a paved yard with trees and a car, and the
  real sample splats (``--splats``) when present;
* the cost of the stricter non-room bar: the evidence of the true box of each lone piece
  (``--pieces`` of them, no decoding): a correct detection on a non-room scan has about that
  support, so a bar above it drops real objects;
* the room judgement alone on more perturbed test rooms (``--judge-rooms``, no decoding): a room
  read as not a room would have its furniture held to the non-room bar.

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
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import iou_matrix
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.io.read import read_gaussians
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.model.synth.nonroom import outdoor_blob, paved_yard, single_object
from graphwrit3r.schemas import GenerateOptions, SceneGraph
from graphwrit3r.schemas.options import DEFAULT_MIN_EVIDENCE

NON_ROOM_BARS = (None, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9)  # None: the rule before non_room_min_evidence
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


SPLATS = ("guitar.compressed.ply", "fruit_drops_minimal.3dgs.ply")  # real captures of no room (../shared/samples)


def scans(rooms: int, objects: int, blobs: int, strength: float, splat_dir: Path | None = None):
    """(name, kind, point cloud or splats, ground truth) of every scan of the run."""
    for i in range(objects):
        cloud, gt = single_object(i)
        yield gt.id, "object", cloud, gt
        cloud, gt = single_object(i, with_floor=True)
        yield f"floor-{gt.id}", "object_on_floor", cloud, gt
    for i in range(blobs):
        yield f"outdoor-{i}", "outdoor", outdoor_blob(i), SceneGraph(id=f"outdoor-{i}")
        cloud, gt = paved_yard(i)
        yield gt.id, "yard", cloud, gt
    if splat_dir is not None:
        for i, name in enumerate(SPLATS):
            if (splat_dir / name).is_file():
                yield f"splat-{i}", "splat", read_gaussians(splat_dir / name), SceneGraph(id=f"splat-{i}")
    config = SynthConfig.preset("v3", make_gaussians=False, scan_artifact_strength=strength)
    for i in range(rooms):
        scene = generate_scene(scene_seed("test", i), config)
        yield f"room-{i}", "room", scene.point_cloud, scene.graph


def decode(args) -> None:
    from graphwrit3r.model import GraphWriter

    writer = GraphWriter.from_pretrained(args.model)
    options = GenerateOptions(min_evidence=None, max_new_tokens=args.max_new_tokens)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, kind, scan, gt in scans(args.rooms, args.objects, args.blobs, args.strength, args.splats):
        if (args.out / f"{name}.json").is_file():
            continue  # decoded by an earlier run into the same --out
        started = time.perf_counter()
        splat = isinstance(scan, GaussianSplat)
        pred = writer.generate(point_cloud=None if splat else scan, gaussians=scan if splat else None, options=options)
        record = {"kind": kind, "gt": gt.model_dump(mode="json"), "pred": pred.model_dump(mode="json")}
        (args.out / f"{name}.json").write_text(json.dumps(record), encoding="utf-8")
        print(f"{name}: {len(pred.objects)} objects, {time.perf_counter() - started:.1f} s, warnings "
              f"{[w.code for w in pred.warnings]}", flush=True)


def _grounding(scan: PointCloud | GaussianSplat, **settings) -> SceneGrounding:
    return SceneGrounding.from_samples(scan.xyz, **settings)


def report(directory: Path, args) -> dict:
    """Scores of the stored graphs, with evidence, the room judgement and warnings measured again on the
    regenerated scans (so a change to grounding is scored without decoding again)."""
    rooms, others = [], []
    for name, kind, scan, _ in scans(args.rooms, args.objects, args.blobs, args.strength, args.splats):
        path = directory / f"{name}.json"
        if not path.is_file():
            continue
        record = json.loads(path.read_text(encoding="utf-8"))
        pred, gt = SceneGraph.model_validate(record["pred"]), SceneGraph.model_validate(record["gt"])
        plain = _grounding(scan)
        evidence = np.array([plain.measure(o).evidence for o in pred.objects], float)
        kept = {}  # per non-room bar (None: none): the objects the writer keeps at the default min_evidence
        for bar in NON_ROOM_BARS:
            rule = _grounding(scan, min_evidence=DEFAULT_MIN_EVIDENCE, non_room_min_evidence=bar)
            rule.ground(pred.objects, [])
            kept[bar] = (np.array([rule.keeps(o) for o in pred.objects], bool), [w.code for w in rule.warnings()])
        if kind == "room":
            rooms.append((name, evidence, true_positives(pred, gt), len(gt.objects), kept, plain.structure.is_room))
        else:
            real = true_positives(pred, gt, same_label=False)
            others.append((name, kind, real, kept, [o.label for o in pred.objects]))
    out: dict = {"rooms": len(rooms), "filter": [], "room_rule": [], "calibration": [], "non_room": [], "non_room_by_kind": [],
                 "true_pieces": true_piece_cost(args.pieces), "judged_rooms": judge_rooms(args.judge_rooms, args.strength)}
    all_ev = np.concatenate([r[1] for r in rooms]) if rooms else np.zeros(0)
    all_tp = np.concatenate([r[2] for r in rooms]) if rooms else np.zeros(0, bool)
    for t in (None, *THRESHOLDS):
        out["filter"].append({"min_evidence": t, **_detection([(r[2], r[1] >= (t or 0), r[3]) for r in rooms])})
    for bar in NON_ROOM_BARS:
        out["room_rule"].append({"non_room_min_evidence": bar, **_detection([(r[2], r[4][bar][0], r[3]) for r in rooms]),
                                 "warned_rooms": [r[0] for r in rooms if r[4][bar][1]],
                                 "judged_not_room": [r[0] for r in rooms if not r[5]]})
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        in_bin = (all_ev >= lo) & (all_ev < hi)
        out["calibration"].append({"bin": f"{lo:.1f}-{min(hi, 1.0):.1f}", "objects": int(in_bin.sum()),
                                   "tp_share": float(all_tp[in_bin].mean()) if in_bin.any() else None})
    for name, kind, real, kept, labels in others:
        out["non_room"].append({
            "scan": name, "kind": kind, "decoded": len(real), "invented": int((~real).sum()), "real": int(real.sum()),
            "warnings": kept[None][1],
            **{f"dropped@{_bar(bar)}": int((~kept[bar][0] & ~real).sum()) for bar in NON_ROOM_BARS},
            **{f"real_kept@{_bar(bar)}": int((kept[bar][0] & real).sum()) for bar in NON_ROOM_BARS},
            "kept_invented": {_bar(bar): [lab for lab, k, r in zip(labels, kept[bar][0], real, strict=True) if k and not r]
                              for bar in NON_ROOM_BARS},
        })
    for kind in [*sorted({r["kind"] for r in out["non_room"]}), "all"]:
        rows = [r for r in out["non_room"] if kind in ("all", r["kind"])]
        out["non_room_by_kind"].append({
            "kind": kind, "scans": len(rows), "invented": sum(r["invented"] for r in rows),
            "warned": sum(bool(r["warnings"]) for r in rows), "real": sum(r["real"] for r in rows),
            **{f"dropped@{_bar(b)}": sum(r[f"dropped@{_bar(b)}"] for r in rows) for b in NON_ROOM_BARS},
            **{f"real_kept@{_bar(b)}": sum(r[f"real_kept@{_bar(b)}"] for r in rows) for b in NON_ROOM_BARS},
        })
    return out


def true_piece_cost(pieces: int) -> dict:
    """Evidence of the true box of each lone piece, and how many of them each non-room bar keeps."""
    evidence = []
    for i in range(pieces):
        cloud, gt = single_object(i)
        evidence.append((gt.objects[0].label, round(_grounding(cloud).measure(gt.objects[0]).evidence, 3)))
    kept = {_bar(b): sum(e >= max(b or 0.0, DEFAULT_MIN_EVIDENCE) for _, e in evidence) for b in NON_ROOM_BARS}
    return {"pieces": len(evidence), "evidence": evidence, "kept": kept}


def judge_rooms(rooms: int, strength: float) -> dict:
    """How many perturbed v3 test rooms the room judgement reads as not a room (their furniture would meet the non-room bar)."""
    config = SynthConfig.preset("v3", make_gaussians=False, scan_artifact_strength=strength)
    misread = []
    for i in range(rooms):
        scene = generate_scene(scene_seed("test", i), config)
        structure = _grounding(scene.point_cloud).structure
        if not structure.is_room:
            misread.append({"room": i, "floor": structure.floor, "wall_length": round(structure.wall_length, 2)})
    return {"rooms": rooms, "not_a_room": misread}


def _bar(bar: float | None) -> str:
    return "off" if bar is None else f"{bar:g}"


def _detection(rooms: list[tuple[np.ndarray, np.ndarray, int]]) -> dict:
    """Pooled precision and recall, mean per-room F1, of (true-positive flags, kept flags, ground-truth count) per room."""
    kept = sum(int(k.sum()) for _, k, _ in rooms)
    tp = sum(int(t[k].sum()) for t, k, _ in rooms)
    n_gt = sum(g for _, _, g in rooms)
    f1 = [2 * int(t[k].sum()) / max(int(k.sum()) + g, 1) for t, k, g in rooms]
    return {"kept": kept, "precision": tp / max(kept, 1), "recall": tp / max(n_gt, 1), "f1": float(np.mean(f1)) if f1 else 0.0}


def print_report(out: dict) -> None:
    print(f"\nperturbed v3 test rooms: {out['rooms']}")
    print(f"{'min_evidence':>12} {'kept':>5} {'precision':>9} {'recall':>7} {'F1':>6}")
    for row in out["filter"]:
        t = "off" if row["min_evidence"] is None else f"{row['min_evidence']:g}"
        print(f"{t:>12} {row['kept']:>5} {100 * row['precision']:>9.1f} {100 * row['recall']:>7.1f} {100 * row['f1']:>6.1f}")
    print(f"\nrooms at min_evidence {DEFAULT_MIN_EVIDENCE:g} per non_room_min_evidence (the rule must leave rooms alone)")
    for row in out["room_rule"]:
        print(f"{_bar(row['non_room_min_evidence']):>12} {row['kept']:>5} {100 * row['precision']:>9.1f} "
              f"{100 * row['recall']:>7.1f} {100 * row['f1']:>6.1f}  warned={row['warned_rooms']} "
              f"not-a-room={row['judged_not_room']}")
    print("\ncalibration (evidence bin, predicted objects, share true positive @0.25)")
    for row in out["calibration"]:
        share = "-" if row["tp_share"] is None else f"{100 * row['tp_share']:.1f}"
        print(f"{row['bin']:>8} {row['objects']:>5} {share:>6}")
    print(f"\nnon-room scans: invented objects dropped at min_evidence {DEFAULT_MIN_EVIDENCE:g} per non_room_min_evidence")
    for row in out["non_room"]:
        drops = " ".join(f"{k}={v}" for k, v in row.items() if k.startswith("dropped@"))
        print(f"{row['scan']:>16} {row['kind']:>15} invented={row['invented']:>3} real={row['real']} "
              f"warnings={row['warnings']} {drops}")
    for row in out["non_room_by_kind"]:
        drops = " ".join(f"{k}={100 * v / max(row['invented'], 1):.0f}%" for k, v in row.items() if k.startswith("dropped@"))
        real = " ".join(f"{k}={v}" for k, v in row.items() if k.startswith("real_kept@"))
        print(f"  {row['kind']:>15}: {row['scans']} scans, {row['warned']} warned, {row['invented']} invented, "
              f"{row['real']} real; {drops}; {real}")
    pieces = out["true_pieces"]
    print(f"\ntrue boxes of {pieces['pieces']} lone pieces kept per non_room_min_evidence: "
          + " ".join(f"{k}={v}" for k, v in pieces["kept"].items()))
    print("  " + ", ".join(f"{label} {e:.2f}" for label, e in pieces["evidence"]))
    judged = out["judged_rooms"]
    if judged["rooms"]:
        print(f"\nperturbed v3 test rooms read as not a room: {len(judged['not_a_room'])} of {judged['rooms']} {judged['not_a_room']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--model", type=Path, default=None)
    parser.add_argument("--rooms", type=int, default=8)
    parser.add_argument("--objects", type=int, default=2)
    parser.add_argument("--blobs", type=int, default=2)
    parser.add_argument("--strength", type=float, default=1.0)
    parser.add_argument("--pieces", type=int, default=12, help="lone pieces whose true box is measured (no decoding)")
    parser.add_argument("--judge-rooms", type=int, default=0, help="perturbed test rooms only judged room or not (no decoding)")
    parser.add_argument("--splats", type=Path, default=Path("../shared/samples/splats"),
                        help="folder of the real sample splats (skipped when missing)")
    parser.add_argument("--max-new-tokens", type=int, default=2000)
    parser.add_argument("--reuse", action="store_true", help="score the graphs stored in --out without decoding")
    args = parser.parse_args()
    if not args.reuse:
        decode(args)
    out = report(args.out, args)
    print_report(out)
    (args.out / "report.json").write_text(json.dumps(out, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
