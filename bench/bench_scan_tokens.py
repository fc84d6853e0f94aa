"""Scan-token resolution benchmark: a coarse checkpoint against the same network with fine tokens.

Usage: ``python bench/bench_scan_tokens.py [--baseline DIR] [--model DIR] [--scenes 4] [--threads 2]``.

``--baseline`` (default: the bundled checkpoint) and ``--model`` (default: the baseline turned into
a fine-token model, ``config_changes={"fine_tokens": True}``, so only the token count differs; the
bundled model already has fine tokens, so compare it against an 80 cm checkpoint given as ``--baseline``) decode
the same synthetic test rooms from their point clouds, one by one, best of 3 rounds with the order
turned each round. Reported per model: scan tokens per room, output tokens, encode / decode / relate
milliseconds, decode milliseconds per output token (the cost of the longer prompt per token, whatever
the two models write) and seconds per room, each with its ratio to the baseline.
Writes ``bench/results/bench_scan_tokens.json``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
import torch
from timing import best_of_turned, sample_rooms

from graphwrit3r.model import GraphWriter
from graphwrit3r.model.checkpoint.store import default_model_dir, load_checkpoint, save_checkpoint
from graphwrit3r.schemas import GenerateOptions

RESULTS = Path(__file__).resolve().parent / "results" / "bench_scan_tokens.json"


def fine_copy(baseline: Path) -> Path:
    """The baseline with fine tokens switched on (its new projection still zero), saved to a temp dir."""
    model, tokenizer = load_checkpoint(baseline, device="cpu", dtype="float32", config_changes={"fine_tokens": True})
    return save_checkpoint(model, tokenizer, Path(tempfile.mkdtemp()) / "fine")


def scan_tokens(writer: GraphWriter, scene) -> int:
    prepared = writer.prepare(scene.point_cloud, None)
    with torch.inference_mode():
        return int(writer.model.encode([prepared])[0].fused.tokens.shape[0])


def decode_one(writer: GraphWriter, scene, options: GenerateOptions) -> dict:
    """The final ``graph`` event's data (graph JSON and output tokens) of one room."""
    events = [e for e in writer.stream(point_cloud=scene.point_cloud, options=options) if e.type == "graph"]
    return events[-1].data


def measure(writers: dict[str, GraphWriter], scenes, options: GenerateOptions, rounds: int = 3) -> dict:
    runs = {name: (lambda w=writer: [decode_one(w, s, options) for s in scenes]) for name, writer in writers.items()}
    best, results = best_of_turned(runs, rounds)
    stats: dict[str, dict] = {}
    for name, writer in writers.items():
        timings = [d["graph"]["timings_ms"] for d in results[name]]
        stats[name] = {k: float(np.mean([t.get(k, 0.0) for t in timings])) for k in ("encode", "decode", "relate")}
        stats[name]["output_tokens"] = float(np.mean([d["tokens"] for d in results[name]]))
        stats[name]["s_per_scene"] = best[name] / len(scenes)
        stats[name]["scan_tokens"] = float(np.mean([scan_tokens(writer, s) for s in scenes]))
    return stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline")
    parser.add_argument("--model")
    parser.add_argument("--scenes", type=int, default=4)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    baseline = Path(args.baseline) if args.baseline else default_model_dir()
    model = Path(args.model) if args.model else fine_copy(baseline)
    writers = {"baseline": GraphWriter.from_pretrained(baseline, device="cpu"),
               "model": GraphWriter.from_pretrained(model, device="cpu")}
    for writer in writers.values():
        writer.warmup()
    scenes = sample_rooms(args.scenes)
    stats = measure(writers, scenes, GenerateOptions(max_new_tokens=2048))
    report = {"baseline": str(baseline), "model": str(model), "threads": args.threads, "scenes": args.scenes,
              "fine_tokens": {n: w.model.config.fine_tokens for n, w in writers.items()}, "stats": stats}
    base = stats["baseline"]
    print(f"{'per room':<28}{'baseline':>12}{'model':>12}{'ratio':>8}")
    for key in ("scan_tokens", "output_tokens", "encode", "decode", "relate", "s_per_scene"):
        b, m = base[key], stats["model"][key]
        digits = 3 if key == "s_per_scene" else 1
        print(f"{key:<28}{b:>12.{digits}f}{m:>12.{digits}f}{(m / b if b else float('nan')):>8.2f}")
    per_token = {n: (s["decode"] + s["relate"]) / max(s["output_tokens"], 1.0) for n, s in stats.items()}
    report["decode_ms_per_output_token"] = per_token
    ratio = per_token["model"] / per_token["baseline"]
    print(f"{'decode ms per output token':<28}{per_token['baseline']:>12.2f}{per_token['model']:>12.2f}{ratio:>8.2f}")
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
