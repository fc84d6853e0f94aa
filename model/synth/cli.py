"""``graphwrit3r synth``: write a split of synthetic scenes to disk in the dataset layout.

Per scene ``NAME.ply`` (binary point cloud), ``NAME.3dgs.ply`` (INRIA 3DGS splats) and
``NAME.graph.json`` (ground-truth ``SceneGraph``), with ``NAME`` = ``synth-<split>-<index>``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from graphwrit3r.cli_output import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_USAGE, report
from graphwrit3r.model.io.ply_write import write_gaussians_ply, write_point_cloud_ply

from .apartment import MAX_ROOMS, MIN_ROOMS, SyntheticApartment, generate_apartment
from .config import GENERATOR_PRESETS, SynthConfig
from .scene import SyntheticScene, generate_scene
from .splits import SPLIT_SIZE, SPLITS, scene_seed

MAX_COUNT = 100_000  # scenes per call; a guard against a typo filling the disk


def scene_paths(out: Path, name: str) -> dict[str, Path]:
    return {"point_cloud": out / f"{name}.ply", "gaussians": out / f"{name}.3dgs.ply", "graph": out / f"{name}.graph.json"}


def write_scene(scene: SyntheticScene | SyntheticApartment, out: Path) -> dict[str, Path]:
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
    parser.add_argument("--preset", choices=sorted(GENERATOR_PRESETS), default=None,
                        help="generator preset (v2: the default scenes, v3 for apartments; v3: model/synth/README.md)")
    parser.add_argument("--layout", choices=("room", "apartment"), default="room",
                        help="room: one room per scene; apartment: 2-8 rooms (--preset v3 rooms) along a corridor")
    parser.add_argument("--rooms", type=int, default=None, help="rooms per apartment (2..8; drawn per seed when left out)")


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.count <= MAX_COUNT:
        return report("synth", "invalid_argument", f"--count must be in 1..{MAX_COUNT}", EXIT_USAGE)
    if args.start < 0 or args.start + args.count > SPLIT_SIZE:
        return report("synth", "invalid_argument", f"scene indices must lie in [0, {SPLIT_SIZE})", EXIT_USAGE)
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return report("synth", "output_unwritable", f"cannot create {out}: {exc}", EXIT_BAD_INPUT)
    config = SynthConfig.preset(args.preset or ("v3" if args.layout == "apartment" else "v2"))
    if args.layout == "apartment":
        if args.rooms is not None and not MIN_ROOMS <= args.rooms <= MAX_ROOMS:
            return report("synth", "invalid_argument", f"--rooms must be in {MIN_ROOMS}..{MAX_ROOMS}", EXIT_USAGE)
        make, describe = (lambda seed: generate_apartment(seed, args.rooms, config)), _describe_apartment
    else:
        make, describe = (lambda seed: generate_scene(seed, config)), _describe_scene
    for index in range(args.start, args.start + args.count):
        scene = make(scene_seed(args.split, index))
        try:
            write_scene(scene, out)
        except OSError as exc:
            return report("synth", "output_unwritable", f"cannot write {scene.name}: {exc}", EXIT_FAILED)
        if not args.quiet:
            print(describe(scene))
    return 0


def _describe_scene(scene: SyntheticScene) -> str:
    return (f"{scene.name}: {len(scene.graph.objects)} objects, {len(scene.graph.relationships)} relationships, "
            f"{len(scene.point_cloud or ())} points, {len(scene.gaussians or ())} splats")


def _describe_apartment(apartment: SyntheticApartment) -> str:
    """Apartments share the scenes' file layout; the graph also holds the ground-truth ``rooms`` layer."""
    return (f"{apartment.name}: {len(apartment.graph.rooms)} rooms ({apartment.area_m2:.0f} m2), "
            f"{len(apartment.graph.objects)} objects, {len(apartment.point_cloud or ())} points, "
            f"{len(apartment.gaussians or ())} splats")
