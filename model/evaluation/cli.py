"""``graphwrit3r eval``: run a model over a dataset directory and print the paper-style table.

Writes ``OUT/<modality>/NAME.pred.json`` and ``NAME.scores.json`` per scene, and
``OUT/summary.json`` (with per-class rows), ``OUT/table.txt`` and ``OUT/per_class.txt`` for the run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pydantic import ValidationError

from graphwrit3r.cli_output import EXIT_BAD_INPUT, EXIT_USAGE, report
from graphwrit3r.schemas.options import DEFAULT_MIN_EVIDENCE, BoxFit, GenerateOptions, Grounding, RelationPass

from .config import MultiPredicate, ScoreConfig
from .grounding import calibration, detection_counts, format_grounding
from .loaders import EvaluationDataError, discover_scenes
from .per_class import format_per_class_table
from .runner import EvalModality, ModelPredictor, StoredPredictions, evaluate, filtered_key, summary_document
from .table import format_percent, format_table

ALL_MODALITIES = "all"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", type=Path, required=True, help="dataset directory (NAME.ply, NAME.graph.json, ...)")
    parser.add_argument("--model", type=Path, default=None, help="checkpoint directory (default: bundled model)")
    parser.add_argument(
        "--modality",
        choices=[*(str(m) for m in EvalModality), ALL_MODALITIES],
        default=str(EvalModality.PCD),
        help="which scan(s) the model sees; 'all' runs pcd, 3dgs and both",
    )
    parser.add_argument("--gt-objects", action="store_true", help="relation-only mode: give the model the GT objects")
    parser.add_argument("--out", type=Path, default=None, help="directory for per-scene and summary JSON")
    parser.add_argument("--limit", type=int, default=None, help="evaluate only the first N scenes (by name)")
    parser.add_argument(
        "--predictions", type=Path, default=None, help="score stored predictions (DIR/NAME.json, or an earlier --out DIR) instead of a model"
    )
    parser.add_argument("--include-none", action="store_true", help="also rank GT 'none' edges (all other pairs)")
    parser.add_argument(
        "--multi-predicate",
        choices=[str(m) for m in MultiPredicate],
        default=str(MultiPredicate.EACH),
        help="how edges with several GT predicates count",
    )
    parser.add_argument("--max-objects", type=int, default=None, help="decode at most N objects per scene")
    parser.add_argument("--max-relationships", type=int, default=None, help="decode at most N relationships")
    parser.add_argument("--max-new-tokens", type=int, default=None, help="decode at most N tokens per scene")
    parser.add_argument(
        "--merge-iou",
        default=None,
        help="merge same-label repeats above this 3D IoU ('none': keep every object; default: the model's 0.25);"
        " with --predictions it is applied to the stored graphs",
    )
    parser.add_argument(
        "--no-align", action="store_true", help="decode scans as stored, without turning their walls onto x and y first"
    )
    parser.add_argument(
        "--relation-pass",
        choices=[p.value for p in RelationPass],
        default=None,
        help="decode relationships in their own pass over the decoded objects (separate, the default) or after them (joint)",
    )
    parser.add_argument(
        "--grounding",
        choices=[g.value for g in Grounding],
        default=Grounding.ON.value,
        help="on (default): decode with every object kept and scored, then report detection with and without"
        " the evidence filter and a calibration table; off: no grounding",
    )
    parser.add_argument(
        "--min-evidence",
        type=float,
        default=DEFAULT_MIN_EVIDENCE,
        help=f"the evidence filter's threshold (default {DEFAULT_MIN_EVIDENCE}, the decoding default)",
    )
    parser.add_argument(
        "--box-fit",
        choices=[b.value for b in BoxFit],
        default=None,
        help="fit decoded furniture boxes to the scan (scan) or keep them as decoded (off); default: the decoding default",
    )
    parser.add_argument("--device", default=None, help="torch device for the model (default: auto)")
    parser.add_argument(
        "--per-class", action="store_true", help="also print per-class recall, precision and centre distance"
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _modalities(choice: str) -> list[EvalModality]:
    return list(EvalModality) if choice == ALL_MODALITIES else [EvalModality(choice)]


def _load_model(path: Path | None, device: str | None):
    """The checkpoint at ``path`` (None: bundled default); load failures become a typed error."""
    from graphwrit3r.model import GraphWriter

    try:
        return GraphWriter.from_pretrained(path, device=device)
    except FileNotFoundError as exc:
        raise EvaluationDataError("model_not_found", str(exc)) from exc
    except (OSError, ValueError, KeyError, RuntimeError) as exc:
        raise EvaluationDataError("model_load_failed", f"{type(exc).__name__}: {exc}") from exc


def _base_options(args: argparse.Namespace) -> GenerateOptions | None:
    limits = {
        "max_objects": args.max_objects,
        "max_relationships": args.max_relationships,
        "max_new_tokens": args.max_new_tokens,
    }
    limits = {k: v for k, v in limits.items() if v is not None}
    if args.no_align:
        limits["align_walls"] = False
    if args.relation_pass is not None:
        limits["relation_pass"] = RelationPass(args.relation_pass)
    if args.merge_iou is not None:
        limits["merge_iou"] = None if args.merge_iou.strip().lower() == "none" else args.merge_iou
    if getattr(args, "box_fit", None) is not None:
        limits["box_fit"] = BoxFit(args.box_fit)
    if getattr(args, "grounding", Grounding.ON.value) == Grounding.OFF.value:
        limits["grounding"] = Grounding.OFF
    elif args.predictions is None:
        limits["min_evidence"] = None  # every object kept and scored; the filter is applied when scoring
    return GenerateOptions(**limits) if limits else None


def run(args: argparse.Namespace) -> int:
    if args.limit is not None and args.limit < 1:
        return report("eval", "invalid_argument", "--limit must be >= 1", EXIT_USAGE)
    if not 0.0 <= args.min_evidence <= 1.0:
        return report("eval", "invalid_argument", "--min-evidence must be in [0, 1]", EXIT_USAGE)
    evidence_filter = args.min_evidence if args.grounding == Grounding.ON.value else None
    try:
        base_options = _base_options(args)
    except ValidationError as exc:
        return report("eval", "invalid_options", f"bad decoding option: {exc.errors()[0]['msg']}", EXIT_BAD_INPUT)
    config = ScoreConfig(include_none=args.include_none, multi_predicate=MultiPredicate(args.multi_predicate))
    try:
        scenes = discover_scenes(args.data, limit=args.limit)
        extra: dict = {"data": str(args.data), "gt_objects": bool(args.gt_objects)}
        if args.predictions is not None:
            predictor = StoredPredictions(args.predictions)
            extra["predictions"] = str(args.predictions)
        else:
            writer = _load_model(args.model, args.device)
            predictor = ModelPredictor(writer)
            extra["model"] = writer.info.model_dump()
        results = evaluate(
            scenes,
            predictor,
            _modalities(args.modality),
            config=config,
            gt_objects=args.gt_objects,
            out_dir=args.out,
            progress=not args.no_progress,
            base_options=base_options,
            evidence_filter=evidence_filter,
        )
    except EvaluationDataError as exc:
        return report("eval", exc.code, exc.message, EXIT_BAD_INPUT)
    table = format_table({name: result.summary(config) for name, result in results.items()})
    print(table)
    grounding_text = _grounding_report(results, config, _modalities(args.modality), evidence_filter)
    if grounding_text:
        print("\n" + grounding_text)
    threshold = config.iou_thresholds[0]
    per_class = {
        name: format_per_class_table(result.per_class(config), threshold) for name, result in results.items()
    }
    if args.per_class:
        for name, text in per_class.items():
            print(f"\n{name}, per class (IoU {threshold:g}):\n{text}")
        for name, result in results.items():
            print(f"\n{name}, per predicate:\n{_predicate_table(result.per_predicate(config))}")
    for name, result in results.items():
        if result.skipped or result.errors:
            print(f"{name}: skipped {dict(result.skipped)}, errors {len(result.errors)}", file=sys.stderr)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        doc = summary_document(results, config, extra)
        (args.out / "summary.json").write_text(json.dumps(doc, indent=1), encoding="utf-8")
        (args.out / "table.txt").write_text(table + "\n", encoding="utf-8")
        if grounding_text:
            (args.out / "grounding.txt").write_text(grounding_text + "\n", encoding="utf-8")
        (args.out / "per_class.txt").write_text(
            "".join(f"{name}:\n{text}\n\n" for name, text in per_class.items()), encoding="utf-8"
        )
    return 0


def _grounding_report(results, config: ScoreConfig, modalities, evidence_filter: float | None) -> str:
    """Detection with and without the evidence filter, and calibration, per modality ('' without a filter)."""
    if evidence_filter is None:
        return ""
    threshold = config.iou_thresholds[0]
    parts = []
    for modality in modalities:
        plain, filtered = results[str(modality)], results[filtered_key(modality, evidence_filter)]
        rows = {}
        for name, result in ((str(modality), plain), (filtered_key(modality, evidence_filter), filtered)):
            rows[name] = detection_counts(result.scores, threshold) | {"f1": result.summary(config).get(f"f1@{threshold:g}")}
        parts.append(f"{modality}: grounding (IoU {threshold:g})\n" + format_grounding(rows, calibration(plain.scores)))
    return "\n\n".join(parts)


def _predicate_table(rows: dict[str, dict[str, float]]) -> str:
    """One line per ground-truth predicate: edges and recall at each k."""
    if not rows:
        return "(no ground-truth edges)"
    keys = [k for k in next(iter(rows.values())) if k != "edges"]
    lines = [f"{'predicate':<18} {'edges':>6} " + " ".join(f"{k.upper():>6}" for k in keys)]
    for name, row in rows.items():
        lines.append(f"{name:<18} {int(row['edges']):>6} " + " ".join(f"{format_percent(row[k]):>6}" for k in keys))
    return "\n".join(lines)
