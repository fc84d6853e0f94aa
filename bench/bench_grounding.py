"""What grounding costs: its share of end-to-end time for a 100k-point room, measured in one run.

One generated test room with about 100,000 points goes through ``GraphWriter.generate`` with
grounding on; the graph's ``timings_ms`` holds the grounding time (cells, every object's
evidence, every relationship's consistency, the room check) beside voxelize, encode, decode
and relate, so the ratio comes from the same run. ``--compare-off`` also decodes the room with
grounding off (best of ``--rounds``, order turned) and prints on/off wall time.

    python bench/bench_grounding.py [--model DIR] [--max-new-tokens 1500] [--compare-off] [--box-fit off|scan]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from timing import best_of_turned

from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas import GenerateOptions
from graphwrit3r.schemas.options import BoxFit

ROOM_CONFIG = SynthConfig(points_per_m2=2000.0, min_points=100_000, max_points=100_000, make_gaussians=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=Path, default=None)
    parser.add_argument("--max-new-tokens", type=int, default=1500)
    parser.add_argument("--compare-off", action="store_true")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--box-fit", choices=["off", "scan"], default=None, help="default: the decoding default")
    args = parser.parse_args()
    from graphwrit3r.model import GraphWriter

    scene = generate_scene(scene_seed("test", 0), ROOM_CONFIG)
    cloud = scene.point_cloud
    writer = GraphWriter.from_pretrained(args.model)
    options = GenerateOptions(max_new_tokens=args.max_new_tokens)
    if args.box_fit is not None:
        options = options.model_copy(update={"box_fit": BoxFit(args.box_fit)})
    started = time.perf_counter()
    graph = writer.generate(point_cloud=cloud, options=options)
    wall = time.perf_counter() - started
    ground_ms = graph.timings_ms["ground"]
    stages = sum(graph.timings_ms.values())
    print(f"room: {len(cloud):,} points, {len(graph.objects)} objects, {len(graph.relationships)} relationships")
    print("timings ms: " + ", ".join(f"{k} {v:.0f}" for k, v in graph.timings_ms.items()))
    print(f"grounding / end-to-end: {ground_ms:.1f} ms / {wall * 1000:.0f} ms = {ground_ms / (wall * 1000):.4f}"
          f" (of the stages' sum: {ground_ms / stages:.4f})")
    # the grounding pass alone, on the same graph and scan, for a stable number on a loaded machine
    started = time.perf_counter()
    grounding = SceneGrounding.from_samples(cloud.xyz, min_evidence=options.min_evidence)
    grounding.ground(list(graph.objects), list(graph.relationships))
    grounding.warnings()
    print(f"grounding alone from raw samples: {(time.perf_counter() - started) * 1000:.1f} ms")
    if args.compare_off:
        off = options.model_copy(update={"grounding": "off"})
        best, _ = best_of_turned(
            {"on": lambda: writer.generate(point_cloud=cloud, options=options),
             "off": lambda: writer.generate(point_cloud=cloud, options=off)},
            args.rounds,
        )
        print(f"wall, best of {args.rounds}: on {best['on']:.2f} s, off {best['off']:.2f} s, on/off {best['on'] / best['off']:.3f}x")


if __name__ == "__main__":
    main()
