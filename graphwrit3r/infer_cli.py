"""``graphwrit3r infer SCAN [--gaussians FILE] [--model DIR] [-o out.json] [--server URL] [--quiet]``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from graphwrit3r.cli_output import EXIT_BAD_INPUT, EXIT_OK, report
from graphwrit3r.progress import LOCAL_STAGES, StageProgress, stages_for


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scan", help="point cloud (PLY) or Gaussian splats (any splat format)")
    parser.add_argument("--gaussians", help="splats of the same scene, for dual-modality input")
    parser.add_argument("--model", help="checkpoint directory (default: the bundled model)")
    parser.add_argument("--options", help="GenerateOptions as a JSON string or @file.json")
    parser.add_argument("--device", help="cpu, cuda, cuda:1 ... (default: CUDA when present)")
    parser.add_argument("--dtype", help="float32, bfloat16 ... (default: bf16 on CUDA, else fp32)")
    parser.add_argument("--server", help="upload to a running server instead of running in-process")
    parser.add_argument("-o", "--output", help="write the graph JSON here (default: stdout)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display and no summary line")


def _options(text: str | None) -> dict:
    if not text:
        return {}
    if text.startswith("@"):
        text = Path(text[1:]).read_text()
    return json.loads(text)


def run(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from graphwrit3r.schemas import GenerateOptions, RelationPass

    try:
        options = GenerateOptions.model_validate(_options(args.options))
    except (ValidationError, json.JSONDecodeError, OSError) as exc:
        return report("infer", "invalid_options", str(exc), EXIT_BAD_INPUT)
    if args.server:
        from graphwrit3r.clients.remote_infer import run_remote

        return run_remote(args.server, args.scan, args.gaussians, options, args.output, progress=False if args.quiet else None)
    separate = options.relation_pass is RelationPass.SEPARATE and options.objects is None
    progress = StageProgress(stages_for(LOCAL_STAGES, separate), enabled=False if args.quiet else None)
    try:
        return _run_local(args, options, progress)
    finally:
        progress.close()


def _run_local(args: argparse.Namespace, options, progress: StageProgress) -> int:
    from graphwrit3r.model.io import read_gaussians, read_scan
    from graphwrit3r.model.io.types import GaussianSplat, ScanFormatError

    try:  # before the model load, so a bad file fails in a second, not after the weights
        scan = read_scan(args.scan)
        splats = read_gaussians(args.gaussians) if args.gaussians else None
    except ScanFormatError as exc:
        return report("infer", exc.code, exc.message, EXIT_BAD_INPUT, exc.details)
    progress.stage("load")
    from graphwrit3r.model import GraphWriter
    from graphwrit3r.schemas import SceneGraph

    try:
        writer = GraphWriter.from_pretrained(args.model, device=args.device, dtype=args.dtype)
    except (FileNotFoundError, ValueError, OSError) as exc:
        return report("infer", "model_unavailable", str(exc), EXIT_BAD_INPUT)
    point_cloud, gaussians = (None, scan) if isinstance(scan, GaussianSplat) else (scan, splats)
    graph = None
    for event in writer.stream(point_cloud=point_cloud, gaussians=gaussians, options=options):
        if event.type == "graph":
            graph = SceneGraph.model_validate(event.data["graph"])
        else:
            progress.feed(event.type, event.data)
    progress.close()
    text = graph.model_dump_json(indent=1)
    if args.output:
        Path(args.output).write_text(text)
    else:
        print(text)
    if not args.quiet and progress.enabled:
        print(f"graph: {len(graph.objects)} objects, {len(graph.relationships)} relationships", file=progress.stream)
    return EXIT_OK
