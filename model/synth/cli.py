"""``graphwrit3r synth``: write a split of synthetic scenes to disk in the dataset layout.

Per scene ``NAME.ply`` (binary point cloud), ``NAME.3dgs.ply`` (INRIA 3DGS splats) and
``NAME.graph.json`` (ground-truth ``SceneGraph``), with ``NAME`` = ``synth-<split>-<index>``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from graphwrit3r.model.io.ply_write import write_gaussians_ply, write_point_cloud_ply

from .config import GENERATOR_PRESETS, SynthConfig
from .scene import SyntheticScene, generate_scene
from .splits import SPLIT_SIZE, SPLITS, scene_seed

MAX_COUNT = 100_000  # scenes per call; a guard against a typo filling the disk


def scene_paths(out: Path, name: str) -> dict[str, Path]:
    return {"point_cloud": out / f"{name}.ply", "gaussians": out / f"{name}.3dgs.ply", "graph": out / f"{name}.graph.json"}


def write_scene(scene: SyntheticScene, out: Path) -> dict[str, Path]:
    """Write one scene's three files into ``out``; returns their paths."""
    paths = scene_paths(out, scene.name)
    if scene.point_cloud is not None:
        write_point_cloud_ply(paths["point_cloud"], scene.point_cloud)
    if scene.gaussians is not None:
        write_gaussians_ply(paths["gaussians"], scene.gaussians)
    paths["graph"].write_text(scene.graph.model_dump_json(indent=1) + "\n", encoding="utf-8")
    return paths


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--split", choices=SPLITS, required=True, help="which seed range to draw scenes from")
    parser.add_argument("--count", type=int, required=True, help=f"number of scenes (1..{MAX_COUNT})")
    parser.add_argument("--out", type=Path, required=True, help="output directory (created if missing)")
    parser.add_argument("--start", type=int, default=0, help="index of the first scene within the split")
    parser.add_argument("--quiet", action="store_true", help="do not print one line per scene")
    parser.add_argument("--preset", choices=sorted(GENERATOR_PRESETS), default="v2",
                        help="generator preset (v2: the default scenes; v3: model/synth/README.md)")


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.count <= MAX_COUNT:
        print(f"graphwrit3r synth: --count must be in 1..{MAX_COUNT}", file=sys.stderr)
        return 2
    if args.start < 0 or args.start + args.count > SPLIT_SIZE:
        print(f"graphwrit3r synth: scene indices must lie in [0, {SPLIT_SIZE})", file=sys.stderr)
        return 2
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"graphwrit3r synth: cannot create {out}: {exc}", file=sys.stderr)
        return 2
    config = SynthConfig.preset(args.preset)
    for index in range(args.start, args.start + args.count):
        scene = generate_scene(scene_seed(args.split, index), config)
        try:
            write_scene(scene, out)
        except OSError as exc:
            print(f"graphwrit3r synth: cannot write {scene.name}: {exc}", file=sys.stderr)
            return 1
        if not args.quiet:
            print(f"{scene.name}: {len(scene.graph.objects)} objects, {len(scene.graph.relationships)} relationships, "
                  f"{len(scene.point_cloud or ())} points, {len(scene.gaussians or ())} splats")
    return 0
