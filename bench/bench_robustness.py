"""Robustness benchmark: a model on clean synthetic test rooms and on each scan perturbation.

Usage: ``python bench/bench_robustness.py [--model DIR] [--rooms 10] [--modality pcd|3dgs|both]
[--preset v3|v2] [--points N] [--conditions clean,y_up,...] [--up-axis z|y|-y|auto] [--max-repeats N|none]
[--max-new-tokens N] [--box-fit off,scan]``.

The first ``--rooms`` rooms of the test split are decoded clean and under every condition of
``graphwrit3r.model.evaluation.robustness.conditions`` (0.3 % strays, 50 points under the floor,
a corridor through each door, one unscanned wall, furniture x0.8 and x1.25, half the points
dropped, the floor at z = -1.3 m, y-up and y-down files, a 1.5 degree tilt, a held-out style
family), generated with the ``--preset`` generator settings (``SynthConfig.preset``). Printed per
condition and modality: F1@0.25 and triplet R@50 with their change against the clean rooms of the
same run, the median predicted/true furniture size over matched pairs, and for the scaling
conditions the scale the furniture came back at (1.0: the model writes templates; the true
scale: it measures). A condition this checkout cannot build is listed as skipped, with why.
``--box-fit off,scan`` runs every condition once per box fit setting (``GenerateOptions.box_fit``)
on the same rooms, one table each, so the fit is compared within one run.
Writes ``bench/results/bench_robustness.json`` (or ``--out``) after every condition, so a long run
that is stopped keeps what it measured.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

import torch
from pydantic import ValidationError

from graphwrit3r.model import GraphWriter
from graphwrit3r.model.evaluation.config import ScoreConfig
from graphwrit3r.model.evaluation.robustness.conditions import CONDITIONS, condition_named
from graphwrit3r.model.evaluation.robustness.runner import (
    benchmark_rooms,
    format_rows,
    json_ready,
    report_rows,
    run_condition,
)
from graphwrit3r.model.evaluation.runner import EvalModality
from graphwrit3r.model.synth import SynthConfig
from graphwrit3r.schemas import BoxFit, GenerateOptions

RESULTS = Path(__file__).resolve().parent / "results" / "bench_robustness.json"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=None, help="checkpoint directory (default: the bundled model)")
    parser.add_argument("--rooms", type=int, default=10, help="test-split rooms per condition")
    parser.add_argument("--modality", choices=["pcd", "3dgs", "both"], default="pcd",
                        help="scans the model sees; 'both' runs pcd, 3dgs and both")
    parser.add_argument("--conditions", default=None, help="comma-separated subset (clean is always run)")
    parser.add_argument("--preset", default="v3", help="generator preset of the rooms (SynthConfig.preset)")
    parser.add_argument("--points", type=int, default=None, help="cap points and splats per room (quick runs)")
    parser.add_argument("--up-axis", default=None, help="GenerateOptions.up_axis for every decode")
    parser.add_argument("--max-repeats", default=None, help="GenerateOptions.max_repeats ('none': never end early)")
    parser.add_argument("--max-new-tokens", type=int, default=None)
    parser.add_argument("--box-fit", default=None,
                        help="comma-separated GenerateOptions.box_fit settings, each run on the same rooms (off,scan)")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    return parser.parse_args(argv)


def _dumped(options: GenerateOptions | None) -> dict | None:
    return None if options is None else options.model_dump(mode="json", exclude_defaults=True)


def modalities(choice: str) -> list[EvalModality]:
    return list(EvalModality) if choice == "both" else [EvalModality(choice)]


def chosen_conditions(names: str | None):
    if names is None:
        return list(CONDITIONS)
    wanted = ["clean", *(n.strip() for n in names.split(",") if n.strip() and n.strip() != "clean")]
    return [condition_named(n) for n in wanted]


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.rooms < 1:
        print("bench_robustness: --rooms must be >= 1", file=sys.stderr)
        return 2
    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        conditions = chosen_conditions(args.conditions)
    except KeyError as exc:
        print(f"bench_robustness: {exc.args[0]}", file=sys.stderr)
        return 2
    fields = {k: v for k, v in {"up_axis": args.up_axis, "max_new_tokens": args.max_new_tokens}.items() if v is not None}
    if args.max_repeats is not None:
        fields["max_repeats"] = None if args.max_repeats.strip().lower() == "none" else int(args.max_repeats)
    try:
        settings = [None] if args.box_fit is None else [BoxFit(v.strip()) for v in args.box_fit.split(",") if v.strip()]
        option_sets = {
            "" if fit is None else f" box_fit={fit}": GenerateOptions(**fields, **({} if fit is None else {"box_fit": fit}))
            if fields or fit is not None else None
            for fit in settings
        }
        caps = {} if args.points is None else {
            "min_points": min(args.points, 20_000), "max_points": args.points,
            "min_splats": min(args.points, 20_000), "max_splats": args.points,
        }
        generator_config = SynthConfig.preset(args.preset, **caps)
    except (ValidationError, ValueError) as exc:
        print(f"bench_robustness: {exc}", file=sys.stderr)
        return 2
    writer = GraphWriter.from_pretrained(args.model)
    score_config = ScoreConfig()
    rooms = benchmark_rooms(args.rooms, generator_config)
    document: dict = {
        "model": writer.info.model_dump(),
        "model_dir": None if args.model is None else str(args.model),
        "rooms": args.rooms,
        "split": "test",
        "preset": args.preset,
        "options": {  # one entry per box fit setting when --box-fit is given
            tag.strip(): _dumped(options) for tag, options in option_sets.items()
        } if args.box_fit is not None else _dumped(option_sets[""]),
        "modalities": {},
        "machine": {"cpu_count": os.cpu_count(), "python": platform.python_version(), "torch_threads": torch.get_num_threads()},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for modality in modalities(args.modality):
        for tag, options in option_sets.items():
            key = f"{modality}{tag}"
            results = {}
            for condition in conditions:
                results[condition.name] = run_condition(
                    condition, rooms, modality, writer.generate, generator_config, score_config, options
                )
                print(f"[{key}] {condition.name}: {results[condition.name].seconds:.1f} s", file=sys.stderr, flush=True)
                done = [c for c in conditions if c.name in results]
                document["modalities"][key] = report_rows(results, done, score_config)
                args.out.write_text(json.dumps(json_ready(document), indent=1), encoding="utf-8")
            print(f"\n{writer.info.name} {writer.info.version}, {args.rooms} {args.preset} test rooms, {key}")
            print(format_rows(document["modalities"][key]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
