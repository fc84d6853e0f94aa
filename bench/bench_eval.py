"""Scoring benchmark: ms per scene of ``score_scene`` and its two hot spots against naive versions.

Usage: ``python bench/bench_eval.py [--objects 25] [--relationships 60] [--repeats 30]``.
Synthetic rooms (random rotated boxes in a 6 x 6 m room, 3DSSG labels and predicates); the
embedding cache is warmed first, so the numbers are the per-scene cost a training loop pays.

* ``iou_matrix`` (circle/z prefilter, then exact clipping) vs exact clipping of every pair.
* ``triplet_rank`` (pruned sort + searchsorted) vs materialising all 160 x 27 x 160 products.
* ``score_scene`` end to end (perfect prediction vs ground truth), against the sum of the two
  naive hot spots as baseline.

Prints a table with ratios against the baseline measured in the same run and writes
``bench/results/bench_eval.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from graphwrit3r.model.evaluation import score_scene
from graphwrit3r.model.evaluation.semantic import triplet_rank
from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import box_iou, iou_matrix
from graphwrit3r.schemas.graph import Relationship, SceneGraph, SceneObject
from graphwrit3r.schemas.vocab import object_classes_3dssg, predicates_3dssg

RESULTS = Path(__file__).resolve().parent / "results" / "bench_eval.json"


def random_scene(n_objects: int, n_relationships: int, seed: int = 0) -> SceneGraph:
    rng = random.Random(seed)
    labels, predicates = object_classes_3dssg(), predicates_3dssg()[1:]
    objects = [
        SceneObject(
            id=i,
            label=rng.choice(labels),
            center=(rng.uniform(0, 6), rng.uniform(0, 6), rng.uniform(0.2, 1.5)),
            size=(rng.uniform(0.2, 1.5), rng.uniform(0.2, 1.5), rng.uniform(0.2, 1.5)),
            yaw=rng.uniform(-3.1, 3.1),
        )
        for i in range(n_objects)
    ]
    seen: set[tuple[int, int, str]] = set()
    while len(seen) < min(n_relationships, n_objects * (n_objects - 1)):
        s, o = rng.sample(range(n_objects), 2)
        seen.add((s, o, rng.choice(predicates)))
    rels = [Relationship(subject=s, predicate=p, object=o) for s, o, p in sorted(seen)]
    return SceneGraph(objects=objects, relationships=rels)


def time_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best * 1000.0


def naive_iou(rows: list[Box], cols: list[Box]) -> np.ndarray:
    return np.array([[box_iou(a, b) for b in cols] for a in rows])


def naive_triplet_rank(s: np.ndarray, p: np.ndarray, o: np.ndarray, i: int, j: int, k: int) -> int:
    products = np.einsum("a,b,c->abc", s, p, o)
    return int((products >= products[i, j, k] * (1 - 1e-9)).sum())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=25)
    parser.add_argument("--relationships", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()

    scene = random_scene(args.objects, args.relationships)
    boxes = [Box.from_object(o) for o in scene.objects]
    score_scene(scene, scene)  # loads the embedder and warms its cache

    rng = np.random.default_rng(0)
    subject, obj = rng.dirichlet(np.ones(160)), rng.dirichlet(np.ones(160))
    predicate = rng.dirichlet(np.ones(27))
    assert triplet_rank(subject, predicate, obj, 3, 4, 5) == naive_triplet_rank(subject, predicate, obj, 3, 4, 5)
    assert np.allclose(iou_matrix(boxes, boxes), naive_iou(boxes, boxes))

    rows = [
        ("iou_matrix all pairs (baseline)", time_ms(lambda: naive_iou(boxes, boxes), args.repeats), "iou"),
        ("iou_matrix prefiltered", time_ms(lambda: iou_matrix(boxes, boxes), args.repeats), "iou"),
        (
            "triplet_rank dense 160x27x160 (baseline)",
            time_ms(lambda: naive_triplet_rank(subject, predicate, obj, 3, 4, 5), args.repeats),
            "triplet",
        ),
        (
            "triplet_rank pruned searchsorted",
            time_ms(lambda: triplet_rank(subject, predicate, obj, 3, 4, 5), args.repeats),
            "triplet",
        ),
        ("score_scene end to end", time_ms(lambda: score_scene(scene, scene), args.repeats), "scene"),
    ]
    baselines = {"iou": rows[0][1], "triplet": rows[2][1]}
    # Naive scene cost: all-pairs IoU plus one dense triplet ranking per relationship.
    baselines["scene"] = rows[0][1] + rows[2][1] * len(scene.relationships)

    print(f"score_scene: {args.objects} objects, {len(scene.relationships)} relationships, best of {args.repeats}")
    print(f"{'case':<42} {'ms':>9} {'vs baseline':>12}")
    records = []
    for name, ms, group in rows:
        ratio = baselines[group] / ms if ms > 0 else float("inf")
        print(f"{name:<42} {ms:>9.3f} {ratio:>11.1f}x")
        records.append({"case": name, "ms": ms, "speedup_vs_baseline": ratio})
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "objects": args.objects,
                "relationships": len(scene.relationships),
                "repeats": args.repeats,
                "naive_scene_ms_estimate": baselines["scene"],
                "rows": records,
                "machine": {"cpu_count": os.cpu_count(), "python": platform.python_version()},
            },
            indent=1,
        ),
        encoding="utf-8",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
