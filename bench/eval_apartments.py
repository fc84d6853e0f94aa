"""Apartments: the partitioned path against decoding each room from its ground-truth crop.

Usage: ``python bench/eval_apartments.py [--apartments 2] [--rooms 5] [--model DIR] [--modality pcd]``.

For each generated apartment (test split, v3 rooms along a corridor, ``model/synth/apartment.py``):

* **partitioned**: the whole scan through ``GraphWriter.generate`` with ``partition=rooms``
  (partition -> regions decoded together -> merge);
* **ground-truth crops** (the reference): each true room (the corridor included) cut out with the
  same margin the partition uses, the crops decoded together (``generate_batch``, ``partition=off``),
  their objects pooled and repeats across crops merged with the writer's IoU rule.

Both are scored against the whole floor's ground truth with ``score_scene`` (F1@0.25/0.5, class-aware
matching); the partition also gets room-count accuracy and polygon IoU (``model/evaluation/rooms.py``).
Writes ``bench/results/eval_apartments.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from graphwrit3r.model import GraphWriter
from graphwrit3r.model.evaluation import score_scene
from graphwrit3r.model.evaluation.metrics import summarize
from graphwrit3r.model.evaluation.rooms import score_rooms
from graphwrit3r.model.generation.merging import merge_duplicates
from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.model.synth import scene_seed
from graphwrit3r.model.synth.apartment import generate_apartment
from graphwrit3r.model.tiling.partition import PartitionConfig
from graphwrit3r.schemas import SceneGraph

RESULTS = Path(__file__).parent / "results" / "eval_apartments.json"


def gt_crop(cloud: PointCloud, polygon, margin: float) -> PointCloud:
    poly = np.asarray(polygon)
    lo, hi = poly.min(axis=0) - margin, poly.max(axis=0) + margin
    keep = ((cloud.xyz[:, :2] >= lo) & (cloud.xyz[:, :2] <= hi)).all(axis=1)
    return PointCloud(xyz=cloud.xyz[keep], rgb=cloud.rgb[keep], normals=None if cloud.normals is None else cloud.normals[keep])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--apartments", type=int, default=2)
    parser.add_argument("--rooms", type=int, default=5)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--model", type=Path, default=None, help="checkpoint dir (default: the bundled model)")
    parser.add_argument("--relationships", type=int, default=0,
                        help="max_relationships (0 by default: F1 scores objects, and the relationships pass doubles the time)")
    args = parser.parse_args()
    writer = GraphWriter.from_pretrained(args.model, device="cpu")
    margin = PartitionConfig().crop_margin_m
    records, tiled_scores, crop_scores = [], [], []
    for index in range(args.start, args.start + args.apartments):
        apt = generate_apartment(scene_seed("test", index), rooms=args.rooms)
        gt = apt.graph
        cloud = apt.point_cloud
        started = time.perf_counter()
        options = {"max_relationships": args.relationships}
        tiled = writer.generate(point_cloud=cloud, options=options | {"partition": "rooms"})
        t_tiled = time.perf_counter() - started
        started = time.perf_counter()
        crops = writer.generate_batch([{"point_cloud": gt_crop(cloud, r.polygon, margin), "options": options | {"partition": "off"}}
                                       for r in gt.rooms])
        pooled, offset = [], 0
        for g in crops:
            pooled += [o.model_copy(update={"id": o.id + offset}) for o in g.objects]
            offset += max((o.id for o in g.objects), default=-1) + 1
        objects, _ = merge_duplicates(pooled, [], 0.25)
        reference = SceneGraph(objects=[o.model_copy(update={"id": i}) for i, o in enumerate(objects)])
        t_crops = time.perf_counter() - started
        s_tiled, s_crop = score_scene(tiled, gt), score_scene(reference, gt)
        tiled_scores.append(s_tiled)
        crop_scores.append(s_crop)
        rooms = score_rooms([r.polygon for r in gt.rooms], [r.polygon for r in tiled.rooms])
        record = {
            "apartment": gt.id, "rooms_true": rooms.true_rooms, "rooms_found": rooms.predicted_rooms,
            "rooms_matched": rooms.matched, "room_count_correct": rooms.count_correct, "room_iou_mean": rooms.mean_iou,
            "room_ious": rooms.ious, "points": len(cloud), "area_m2": apt.area_m2, "gt_objects": len(gt.objects),
            "tiled": {"f1@0.25": s_tiled.f1[0.25], "f1@0.5": s_tiled.f1[0.5], "objects": len(tiled.objects),
                      "relationships": len(tiled.relationships), "seconds": t_tiled},
            "gt_crops": {"f1@0.25": s_crop.f1[0.25], "f1@0.5": s_crop.f1[0.5], "objects": len(reference.objects),
                         "seconds": t_crops},
        }
        records.append(record)
        print(json.dumps(record), flush=True)
    summary = {
        "apartments": len(records), "rooms_per_apartment": args.rooms,
        "tiled": summarize(tiled_scores), "gt_crops": summarize(crop_scores),
        "room_count_accuracy": float(np.mean([r["room_count_correct"] for r in records])),
        "room_recall": float(np.mean([r["rooms_matched"] / r["rooms_true"] for r in records])),
        "room_iou_mean": float(np.mean([r["room_iou_mean"] for r in records])),
    }
    print(json.dumps(summary, indent=1))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"summary": summary, "apartments": records}, indent=1) + "\n")


if __name__ == "__main__":
    main()
