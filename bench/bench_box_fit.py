"""Box fit benchmark: detection and furniture sizes with boxes as decoded and fitted to the scan.

Usage: ``python bench/bench_box_fit.py [--model DIR] [--data DIR ...] [--limit N] [--rooms 10]
[--preset v4] [--conditions clean,furniture_x1.25,furniture_x0.8] [--check 1] [--threads 1] [--out FILE]``.

Each scene is decoded once with ``box_fit`` off (every other option at its default) and the same
graph is then fitted as ``box_fit: "scan"`` fits it while decoding: on the grounding cells of the
same prepared scan, in decode order (the fit changes no decoded token, so the two graphs differ in
their boxes only). That compares the two settings on identical decodes at the cost of one. The
first ``--check`` scenes are also decoded with ``box_fit: "scan"`` and must give the fitted graph.

``--predictions`` takes the box_fit-off graphs of each ``--data`` directory from an earlier
``graphwrit3r eval --out`` instead of decoding them (the eval keeps every object: ``min_evidence``
null), so the fit is measured on stored decodes without the model decoding.

Scenes: every ``NAME.ply`` + ``NAME.graph.json`` of each ``--data`` directory (point cloud), and the
first ``--rooms`` generated test rooms under each ``--conditions`` entry of the robustness benchmark.
Printed per set and setting: F1@0.25, F1@0.5, F1@0.25 of the objects with evidence >= the default
``min_evidence`` (the same as F1@0.25 for graphs decoded with the defaults, which dropped the rest), the median predicted/true furniture size over matched
pairs and, for the scaling conditions, the scale the furniture came back at (relative to clean).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

from graphwrit3r.model import GraphWriter
from graphwrit3r.model.evaluation.config import ScoreConfig
from graphwrit3r.model.evaluation.loaders import discover_scenes, load_graph_json
from graphwrit3r.model.evaluation.matching import match_objects
from graphwrit3r.model.evaluation.metrics import score_scene
from graphwrit3r.model.evaluation.robustness.conditions import condition_named
from graphwrit3r.model.evaluation.robustness.runner import benchmark_rooms, furniture_size_ratios
from graphwrit3r.model.generation.scene_run import SceneRequest
from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import iou_matrix
from graphwrit3r.model.grounding.box_fit import is_fitted_label
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.io import read_point_cloud
from graphwrit3r.model.synth import SynthConfig
from graphwrit3r.schemas import BoxFit, GenerateOptions, SceneGraph
from graphwrit3r.schemas.options import DEFAULT_MIN_EVIDENCE

RESULTS = Path(__file__).resolve().parent / "results" / "bench_box_fit.json"
SETTINGS = ("off", "scan")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=None, help="checkpoint directory (default: the bundled model)")
    parser.add_argument("--data", type=Path, action="append", default=[], help="dataset directory (repeatable)")
    parser.add_argument("--predictions", type=Path, action="append", default=[],
                        help="stored graphs (an eval --out DIR/MODALITY) decoded with box_fit off, one per --data, in"
                        " order: fitted instead of decoding again")
    parser.add_argument("--limit", type=int, default=None, help="first N scenes of each --data directory")
    parser.add_argument("--rooms", type=int, default=10, help="generated test rooms per condition")
    parser.add_argument("--preset", default="v4", help="generator preset of the rooms")
    parser.add_argument("--conditions", default="clean,furniture_x1.25,furniture_x0.8",
                        help="robustness conditions to generate rooms under ('' for none)")
    parser.add_argument("--check", type=int, default=1, help="scenes also decoded with box_fit scan, to compare")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    return parser.parse_args(argv)


def refitted(writer: GraphWriter, request: SceneRequest, graph: SceneGraph) -> SceneGraph:
    """``graph`` (decoded with box_fit off) with its boxes fitted as box_fit scan fits them while decoding."""
    opts = request.options
    prepared = writer.prepare(request.point_cloud, request.gaussians, seed=opts.seed or 0,
                              align_walls=opts.align_walls, up_axis=opts.up_axis)
    grounding = SceneGrounding.from_prepared(prepared, min_evidence=None, fit_boxes=True)
    plain = [o.model_copy(update={"evidence": None, "evidence_detail": None}) for o in graph.objects]
    objects, _ = grounding.ground(plain, [])
    return graph.model_copy(update={"objects": objects})


def labelled_size_ratios(pred: SceneGraph, gt: SceneGraph, config: ScoreConfig) -> list[float]:
    """(predicted / true volume)^(1/3) of matched ground-truth objects that are not room shell."""
    gt_boxes = [Box.from_object(o) for o in gt.objects]
    pred_boxes = [Box.from_object(o) for o in pred.objects]
    matching = match_objects(iou_matrix(gt_boxes, pred_boxes), gt_boxes, pred_boxes, config.max_center_distance)
    return [
        (pred_boxes[p].volume / max(gt_boxes[g].volume, 1e-12)) ** (1 / 3)
        for g, p in enumerate(matching.gt_to_pred)
        if p >= 0 and is_fitted_label(gt.objects[g].label)
    ]


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    writer = GraphWriter.from_pretrained(args.model)
    config = ScoreConfig()
    options = GenerateOptions(box_fit=BoxFit.OFF)
    checks = args.check
    sets: dict[str, dict[str, dict[str, list[float]]]] = {}

    def run(name: str, point_cloud, gt: SceneGraph, ratios, stored: SceneGraph | None = None) -> None:
        nonlocal checks
        request = SceneRequest(point_cloud=point_cloud, options=options)
        graphs = {"off": stored if stored is not None else writer.generate(point_cloud=point_cloud, options=options)}
        graphs["scan"] = refitted(writer, request, graphs["off"])
        if checks > 0:
            checks -= 1
            decoded = writer.generate(point_cloud=point_cloud, options=options.model_copy(update={"box_fit": BoxFit.SCAN}))
            if decoded.objects != graphs["scan"].objects:
                raise SystemExit(f"bench_box_fit: {name}: the refitted graph differs from box_fit scan's")
        for setting, graph in graphs.items():
            scores = score_scene(graph, gt, config)
            row = sets.setdefault(name, {}).setdefault(setting, {"f1@0.25": [], "f1@0.5": [], "size": [], "fitted": [], "ev": []})
            supported = [o for o in graph.objects if o.evidence is None or o.evidence >= DEFAULT_MIN_EVIDENCE]
            row["ev"].append(score_scene(graph.model_copy(update={"objects": supported}), gt, config).f1[0.25])
            row["f1@0.25"].append(scores.f1[0.25])
            row["f1@0.5"].append(scores.f1[0.5])
            row["size"].extend(ratios(graph))
            row["fitted"].append(sum((o.evidence_detail or {}).get("box_fit", 0.0) for o in graph.objects))

    started = time.perf_counter()
    for k, directory in enumerate(args.data):
        stored = args.predictions[k] if k < len(args.predictions) else None
        for scene in discover_scenes(directory, args.limit):
            gt = load_graph_json(scene.graph)
            graph = None if stored is None else load_graph_json(stored / f"{scene.name}.pred.json")
            run(directory.name, read_point_cloud(scene.point_cloud), gt, lambda g, gt=gt: labelled_size_ratios(g, gt, config), graph)
            print(f"{directory.name} {scene.name}: {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
    generator = SynthConfig.preset(args.preset)
    conditions = [condition_named(c.strip()) for c in args.conditions.split(",") if c.strip()]
    rooms = benchmark_rooms(args.rooms, generator) if conditions else []
    for condition in conditions:
        for seed, clean in rooms:
            scene = condition.perturb(clean, seed, generator)
            run(condition.name, scene.point_cloud, scene.graph, lambda g, s=scene: furniture_size_ratios(g, s, config))
        print(f"{condition.name}: {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)

    table = {}
    for name, by_setting in sets.items():
        for setting in SETTINGS:
            row = by_setting[setting]
            table[f"{name} {setting}"] = {
                "scenes": len(row["f1@0.25"]),
                "f1@0.25": float(np.mean(row["f1@0.25"])),
                "f1@0.5": float(np.mean(row["f1@0.5"])),
                "f1@0.25_evidence": float(np.mean(row["ev"])),
                "size_ratio": float(np.median(row["size"])) if row["size"] else math.nan,
                "fitted_objects": float(np.sum(row["fitted"])),
            }
            scale = next((c.furniture_scale for c in conditions if c.name == name), None)
            clean = table.get(f"clean {setting}")
            if scale is not None and clean is not None:
                table[f"{name} {setting}"]["returned_scale"] = scale * table[f"{name} {setting}"]["size_ratio"] / clean["size_ratio"]
    print(f"\n{writer.info.name} {writer.info.version}, default options, box_fit off against the same decodes fitted")
    print(f"{'set':<28} {'scenes':>6} {'F1@.25':>7} {'F1@.5':>7} {'ev>=.4':>7} {'size':>6} {'scale':>6} {'fitted':>6}")
    for key, row in table.items():
        scale = f"{row['returned_scale']:6.3f}" if "returned_scale" in row else f"{'':>6}"
        print(f"{key:<28} {row['scenes']:>6} {row['f1@0.25']:7.3f} {row['f1@0.5']:7.3f} {row['f1@0.25_evidence']:7.3f}"
              f" {row['size_ratio']:6.3f} {scale}"
              f" {row['fitted_objects']:6.0f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"model": writer.info.model_dump(), "rows": table}, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
