"""What wall alignment adds to preparing a scan: measuring the walls' direction and turning the scan.

Baseline, measured in the same run: preparing the scan (voxelize, features, voxel budget) without
alignment, which every request pays anyway. Writes ``bench/results/bench_alignment.json``.

    python bench/bench_alignment.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
from pathlib import Path

import numpy as np
from timing import best_of

from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.model.preprocess.scene import prepare_scene
from graphwrit3r.model.preprocess.wall_alignment import scan_wall_alignment
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed

RESULTS = Path(__file__).resolve().parent / "results" / "bench_alignment.json"


def _denser(cloud: PointCloud, factor: int, rng: np.random.Generator) -> PointCloud:
    """The same room with ``factor`` times the points (jittered copies), like a dense scanner's output."""
    xyz = np.concatenate([cloud.xyz + rng.normal(0, 0.005, cloud.xyz.shape).astype(np.float32) for _ in range(factor)])
    return PointCloud(xyz=xyz, rgb=np.tile(cloud.rgb, (factor, 1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    room = generate_scene(scene_seed("test", 4), SynthConfig(make_gaussians=False)).point_cloud
    rng = np.random.default_rng(0)
    rows = []
    print(f"{'scan':<28}{'prepare s':>11}{'align s':>10}{'ratio':>8}{'angle deg':>11}")
    for name, cloud in (("test room 4", room), ("test room 4, 2 M points", _denser(room, max(1, 2_000_000 // len(room)), rng))):
        def prepare(c=cloud):
            return prepare_scene(c, None, cell_size=0.025, max_voxels=6000)

        def align(c=cloud):
            return scan_wall_alignment(c, None).point_cloud(c)

        base, extra = best_of(prepare, args.repeats), best_of(align, args.repeats)
        angle = math.degrees(scan_wall_alignment(cloud, None).angle)
        rows.append({"scan": name, "points": len(cloud), "prepare_seconds": base, "align_seconds": extra,
                     "ratio_vs_prepare": extra / base, "angle_degrees": angle})
        print(f"{name:<28}{base:>11.3f}{extra:>10.3f}{extra / base:>8.2f}{angle:>11.2f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"repeats": args.repeats, "rows": rows,
                                   "machine": {"python": platform.python_version(), "numpy": np.__version__}}, indent=2))


if __name__ == "__main__":
    main()
