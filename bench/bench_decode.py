"""Decode benchmark: tokens per scene, prefill, decode ms/token with vs without the grammar, stages, batching.

Usage: ``python bench/bench_decode.py [--model DIR] [--scenes 4] [--skip-qwen] [--qwen-tokens 48]``;
``--grammar-only`` (the grammar overhead alone) and ``--loops-only`` (it and the loop comparison) are quicker.
Without ``--model`` it uses the bundled default checkpoint, or a tiny random one when none is bundled.

* grammar overhead: the same token sequence is replayed through the LLM with the same forward
  widths, cache size and threads (teacher-forced, no grammar, no sampling); both runs include the
  prefill and run in the same rounds, the order turned each round (``--rounds``, best of);
  constrained / replay − 1 is the cost of llguidance masks, sampling and parsing (target ≤ 5 %).
* batching: scenes/s for the same 4 and 8 scenes decoded as one batch (``generate_batch``) against
  one by one. (Comparing against batch 1 on the first scene alone said more about that scene's
  length than about batching: a batch runs until its longest graph is done.)
* decoding variants, same scenes one by one: relationships in their own pass over the merged
  objects (the default) against after the objects in one pass, and the model's trained words
  against free text; seconds per scene (best of 3 rounds, the order turned each round), against
  the single-pass free-text decode.
* loops: decode ms/token of the loop before the static KV cache (loaded from git) against this one on
  the same prompts, and this one with the old loop's thread count.
* Qwen2.5-0.5B shape (random weights, bf16 on CPU): our grammar loop vs plain ``model.generate``
  (greedy, same prompt embeddings, no grammar, as many new tokens as ours emitted), ms per emitted token.
Prints a table and writes ``bench/results/bench_decode.json``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np
import torch
from timing import best_of_turned, sample_rooms

from graphwrit3r.model import GraphWriter
from graphwrit3r.model.checkpoint.store import default_model_dir
from graphwrit3r.model.generation.decoding import DecodeRequest, decode, decode_threads
from graphwrit3r.model.generation.static_kv import StaticKVDecoder
from graphwrit3r.schemas import GenerateOptions

RESULTS = Path(__file__).resolve().parent / "results" / "bench_decode.json"


def load_writer(model: str | None, tiny: bool = False) -> GraphWriter:
    if model:
        return GraphWriter.from_pretrained(model, device="cpu")
    if not tiny and (default_model_dir() / "config.json").exists():
        return GraphWriter.from_pretrained(None, device="cpu")
    from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

    return GraphWriter.from_pretrained(make_random_checkpoint(Path(tempfile.mkdtemp()) / "tiny"), device="cpu")


OLD_LOOP_REF = "78391ce"  # the decode loop before the static KV cache, loaded from git for the comparison
OLD_IMPORTS = {  # where the old loop's imports live now
    "graphwrit3r.model.grammar": "graphwrit3r.model.language.grammar",
    "graphwrit3r.model.language": "graphwrit3r.model.language.codec",
}


def old_decoding(ref: str = OLD_LOOP_REF) -> ModuleType:
    """The decode loop as of ``ref`` (then ``model/decoding.py``), imported from git as its own module.

    Its imports are pointed at the modules' current places (``OLD_IMPORTS``).
    """
    root = Path(__file__).resolve().parents[1]
    source = subprocess.run(["git", "show", f"{ref}:model/decoding.py"], cwd=root, check=True,
                            capture_output=True, text=True).stdout
    for old, new in OLD_IMPORTS.items():
        source = source.replace(f"from {old} import", f"from {new} import")
    path = Path(tempfile.mkdtemp()) / "old_decoding.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("old_decoding", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["old_decoding"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def forward_capacity(prompt_tokens: int, options: GenerateOptions) -> int:
    """The static cache size the loop allocates for one scene, so the replay's cache is the same."""
    return prompt_tokens + min(options.max_new_tokens, 1024) + 64


@torch.inference_mode()
def replay(llm, prompt: torch.Tensor, widths: list[int], tokens: list[int], capacity: int) -> None:
    """Prefill + the same forwards as the constrained run, without grammar or sampling.

    Through the same static-KV forward, cache size and thread setting as the loop, so the
    difference is the grammar's (masks, sampling, forced-token search, parsing).
    """
    threads = decode_threads(llm)
    before = torch.get_num_threads()
    torch.set_num_threads(threads or before)
    try:
        forward = StaticKVDecoder(llm, 1, capacity)
        forward.forward(torch.arange(prompt.shape[0])[None], None, inputs_embeds=prompt[None])
        pos = prompt.shape[0]
        k = 0
        for w in widths:
            ids = torch.tensor([tokens[k : k + w]])
            logits = forward.forward(torch.arange(pos, pos + w)[None], None, input_ids=ids)
            torch.argmax(logits[0])
            pos += w
            k += w
    finally:
        torch.set_num_threads(before)


def constrained(writer: GraphWriter, prompt: torch.Tensor, options: GenerateOptions):
    """One scene through our loop (prefill included); its DecodeResult."""
    result = None
    for item in decode(writer.model.llm, writer.grammar_tokenizer, [DecodeRequest(prompt, options)],
                       pad_token_id=writer.config.pad_token_id):
        if isinstance(item, tuple):
            result = item[1]
    return result


def record_run(writer: GraphWriter, scene, options: GenerateOptions) -> dict:
    """One scene's prompt, and the forward widths and tokens of its constrained decode, for the replay."""
    prepared = writer.prepare(scene.point_cloud, None)
    with torch.inference_mode():
        enc = writer.model.encode([prepared])[0]
        prompt = writer.prompt.embeds(writer.model, writer.model.project(enc))
    widths: list[int] = []
    original = StaticKVDecoder.forward

    def recording_forward(self, positions, filled, input_ids=None, inputs_embeds=None, last=None):
        if input_ids is not None:
            widths.append(input_ids.shape[1] if filled is None else int(filled[0].sum()))
        return original(self, positions, filled, input_ids, inputs_embeds, last)

    StaticKVDecoder.forward = recording_forward
    try:
        result = constrained(writer, prompt, options)
    finally:
        StaticKVDecoder.forward = original
    capacity = forward_capacity(prompt.shape[0], options)
    with torch.inference_mode():
        start = time.perf_counter()
        StaticKVDecoder(writer.model.llm, 1, capacity).forward(torch.arange(prompt.shape[0])[None], None,
                                                              inputs_embeds=prompt[None])
        prefill = time.perf_counter() - start
    ids = writer.tokenizer.encode(result.text, add_special_tokens=False)
    widths = [w for w in widths if w > 0]
    return {"prompt": prompt, "widths": widths, "ids": ids + [writer.config.pad_token_id] * (sum(widths) - len(ids)),
            "capacity": capacity, "tokens": result.tokens, "forwards": len(widths), "prefill_ms": prefill * 1000,
            "prompt_tokens": prompt.shape[0]}


def grammar_overhead(writer: GraphWriter, runs: list[dict], options: GenerateOptions, rounds: int) -> dict:
    """The constrained decode and the replay of its forwards, prefill in both, best of ``rounds`` turned rounds."""
    llm = writer.model.llm

    def constrained_all():
        return [constrained(writer, r["prompt"], options).tokens for r in runs]

    def replay_all():
        for r in runs:
            replay(llm, r["prompt"], r["widths"], r["ids"], r["capacity"])

    best, results = best_of_turned({"constrained": constrained_all, "replay": replay_all}, rounds)
    assert results["constrained"] == [r["tokens"] for r in runs], "the constrained decode is not repeatable"
    tokens = sum(r["tokens"] for r in runs)
    return {"rounds": rounds, "tokens": tokens, "constrained_s": best["constrained"], "replay_s": best["replay"],
            "ratio": best["constrained"] / best["replay"],
            "overhead_fraction": (best["constrained"] - best["replay"]) / best["replay"]}


def loop_comparison(writer: GraphWriter, scenes, options: GenerateOptions, threads: int, rounds: int = 2) -> dict:
    """ms per token of today's loop (git ``OLD_LOOP_REF``) vs this loop on the same prompts, best of ``rounds`` turned.

    "new, N threads" pins the thread count to the old loop's, so the static cache's share and the
    thread policy's share of the speed-up are told apart. Greedy, so all three write the same text.
    """
    old = old_decoding()
    llm = writer.model.llm
    prompts = []
    with torch.inference_mode():
        for scene in scenes:
            prepared = writer.prepare(scene.point_cloud, None)
            prompts.append(writer.prompt.embeds(writer.model, writer.model.project(writer.model.encode([prepared])[0])))

    def run(module_decode, request_type):
        def go():
            out = []
            for prompt in prompts:
                for item in module_decode(llm, writer.grammar_tokenizer, [request_type(prompt, options)],
                                          pad_token_id=writer.config.pad_token_id):
                    if isinstance(item, tuple):
                        out.append(item[1])
            return out
        return go

    def pinned():
        previous = os.environ.get("GRAPHWRIT3R_DECODE_THREADS")
        os.environ["GRAPHWRIT3R_DECODE_THREADS"] = str(threads)
        try:
            return run(decode, DecodeRequest)()
        finally:
            if previous is None:
                del os.environ["GRAPHWRIT3R_DECODE_THREADS"]
            else:
                os.environ["GRAPHWRIT3R_DECODE_THREADS"] = previous

    runs = {"old loop": run(old.decode, old.DecodeRequest), "new loop": run(decode, DecodeRequest),
            f"new loop, {threads} threads": pinned}
    best, results = best_of_turned(runs, rounds)
    tokens = sum(r.tokens for r in results["old loop"])
    same = all([r.text for r in results[name]] == [r.text for r in results["old loop"]] for name in runs)
    return {"tokens": tokens, "same_text": same,
            "ms_per_token": {name: best[name] * 1000 / max(tokens, 1) for name in runs}}


def qwen_comparison(tokens: int, prompt_len: int) -> dict:
    from graphwrit3r.model.checkpoint.factory import new_model

    torch.manual_seed(0)
    model, tokenizer = new_model("qwen2.5-0.5b")
    model = model.to(torch.bfloat16).eval()
    writer = GraphWriter(model, tokenizer)
    prompt = torch.randn(prompt_len, model.config.llm.hidden_size, dtype=torch.bfloat16) * 0.02
    options = GenerateOptions(max_new_tokens=tokens + 2, labels=["chair", "table", "sofa"], max_objects=50)
    t0 = time.perf_counter()
    result = None
    for item in decode(model.llm, writer.grammar_tokenizer, [DecodeRequest(prompt, options)], pad_token_id=0):
        if isinstance(item, tuple):
            result = item[1]
    ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    with torch.inference_mode():
        # The same number of new tokens as ours emitted, so both timings hold one prefill and equal decode work
        # (a random model may close its JSON after a few tokens, and then the prefill dominates both).
        out = model.llm.generate(inputs_embeds=prompt[None], max_new_tokens=result.tokens, min_new_tokens=result.tokens,
                                 do_sample=False,
                                 attention_mask=torch.ones(1, prompt_len, dtype=torch.long), pad_token_id=0)
    plain = time.perf_counter() - t0
    plain_tokens = out.shape[1]
    return {"ours_ms_per_token": ours * 1000 / max(result.tokens, 1), "ours_tokens": result.tokens,
            "generate_ms_per_token": plain * 1000 / max(plain_tokens, 1), "generate_tokens": plain_tokens}


VARIANTS = {
    "joint pass, free text": {"relation_pass": "joint", "open_vocabulary": True},
    "joint pass, trained words": {"relation_pass": "joint"},
    "separate pass, trained words (default)": {},
}


def variant_runs(writer: GraphWriter, scenes, options: GenerateOptions, rounds: int = 3) -> dict:
    """Seconds (best of ``rounds``, the order turned each round) and relationships per scene per variant."""
    variants = {name: GenerateOptions.model_validate(options.model_dump() | u) for name, u in VARIANTS.items()}

    def decode_all(variant: GenerateOptions) -> list:
        return [writer.generate(point_cloud=s.point_cloud, options=variant) for s in scenes]

    runs = {name: (lambda v=variant: decode_all(v)) for name, variant in variants.items()}
    best, graphs = best_of_turned(runs, rounds)
    return {
        name: {
            "s_per_scene": best[name] / len(scenes),
            "relationships_per_scene": float(np.mean([len(g.relationships) for g in graphs[name]])),
        }
        for name in variants
    }


def print_overhead(writer: GraphWriter, runs: list[dict], overhead: dict) -> None:
    tokens = overhead["tokens"]
    print(f"model {writer.info.name}: {tokens / len(runs):.0f} tokens/scene in "
          f"{np.mean([r['forwards'] for r in runs]):.0f} forwards, prompt {np.mean([r['prompt_tokens'] for r in runs]):.0f} tokens, "
          f"prefill {np.mean([r['prefill_ms'] for r in runs]):.1f} ms; best of {overhead['rounds']} turned rounds, "
          f"prefill in both, load average {os.getloadavg()[0]:.1f}")
    print(f"{'ms/token, replay of the same forwards':<44}{overhead['replay_s'] * 1000 / tokens:>12.2f}{1.0:>10.2f}")
    print(f"{'ms/token, constrained decode':<44}{overhead['constrained_s'] * 1000 / tokens:>12.2f}"
          f"{overhead['ratio']:>10.3f}   (grammar overhead {overhead['overhead_fraction'] * 100:+.1f} %, target <= 5 %)")


def print_loops(loops: dict) -> None:
    old_ms = loops["ms_per_token"]["old loop"]
    for name, ms in loops["ms_per_token"].items():
        print(f"{'decode ms/token, ' + name:<44}{ms:>12.2f}{old_ms / ms:>10.2f}x faster")
    print(f"same text from all loops: {loops['same_text']}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model")
    parser.add_argument("--tiny", action="store_true", help="a tiny random checkpoint (the code path, not a figure)")
    parser.add_argument("--scenes", type=int, default=4)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--skip-qwen", action="store_true")
    parser.add_argument("--qwen-tokens", type=int, default=48)
    parser.add_argument("--loops-only", action="store_true",
                        help="only the grammar overhead and the old-vs-new loop comparison (a few minutes)")
    parser.add_argument("--grammar-only", action="store_true", help="only the grammar overhead")
    parser.add_argument("--rounds", type=int, default=3, help="turned rounds of the grammar overhead")
    parser.add_argument("--max-new-tokens", type=int, default=2048)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    writer = load_writer(args.model, args.tiny)
    writer.warmup()
    scenes = sample_rooms(args.scenes if args.loops_only else max(args.scenes, 8))
    options = GenerateOptions(max_new_tokens=args.max_new_tokens)
    runs = [record_run(writer, s, options) for s in scenes[: args.scenes]]
    tokens = np.array([r["tokens"] for r in runs])
    overhead = grammar_overhead(writer, runs, options, args.rounds)
    print_overhead(writer, runs, overhead)
    if args.grammar_only or args.loops_only:
        loops = None if args.grammar_only else loop_comparison(writer, scenes[: args.scenes], options, args.threads)
        if loops:
            print_loops(loops)
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        RESULTS.with_name("bench_decode_loops.json").write_text(json.dumps({"grammar": overhead, "loops": loops}, indent=1))
        return
    in_turn = []  # (wall seconds, stage timings) of each scene decoded on its own: the stages and the batching baseline
    for s in scenes:
        t0 = time.perf_counter()
        graph = writer.generate(point_cloud=s.point_cloud, options=options)
        in_turn.append((time.perf_counter() - t0, graph.timings_ms))
    stages = [timings for _, timings in in_turn[: args.scenes]]
    stage_ms = {k: float(np.mean([t[k] for t in stages])) for k in stages[0]}
    batching = {}
    for b in (4, 8):
        t0 = time.perf_counter()
        writer.generate_batch([{"point_cloud": s.point_cloud, "options": options} for s in scenes[:b]])
        batched = b / (time.perf_counter() - t0)
        batching[b] = {"one_by_one": b / sum(wall for wall, _ in in_turn[:b]), "batched": batched}
    variants = variant_runs(writer, scenes[: args.scenes], options)
    loops = loop_comparison(writer, scenes[: args.scenes], options, args.threads)
    report = {
        "model": writer.info.model_dump(),
        "tokens_per_scene": float(tokens.mean()),
        "forwards_per_scene": float(np.mean([r["forwards"] for r in runs])),
        "prompt_tokens": float(np.mean([r["prompt_tokens"] for r in runs])),
        "prefill_ms": float(np.mean([r["prefill_ms"] for r in runs])),
        "decode_ms_per_token_with_grammar": overhead["constrained_s"] * 1000 / tokens.sum(),
        "decode_ms_per_token_replay_no_grammar": overhead["replay_s"] * 1000 / tokens.sum(),
        "grammar_overhead_fraction": overhead["overhead_fraction"],
        "grammar_overhead": overhead,
        "stage_ms": stage_ms,
        "scenes_per_s": batching,
        "variants": variants,
        "loops": loops,
    }
    if not args.skip_qwen:
        report["qwen2.5_0.5b_bf16"] = qwen_comparison(args.qwen_tokens, prompt_len=256)
    print(f"model {report['model']['name']}: {report['tokens_per_scene']:.0f} tokens/scene in "
          f"{report['forwards_per_scene']:.0f} forwards, prompt {report['prompt_tokens']:.0f} tokens")
    print(f"{'metric':<44}{'value':>12}{'ratio':>10}")
    base = report["decode_ms_per_token_replay_no_grammar"]
    print(f"{'decode ms/token, replay without grammar':<44}{base:>12.2f}{1.0:>10.2f}")
    print(f"{'decode ms/token, with grammar':<44}{report['decode_ms_per_token_with_grammar']:>12.2f}"
          f"{report['decode_ms_per_token_with_grammar'] / base:>10.2f}")
    print(f"{'prefill ms':<44}{report['prefill_ms']:>12.1f}")
    for k, v in stage_ms.items():
        print(f"{'stage ' + k + ' ms':<44}{v:>12.1f}")
    for b, v in batching.items():
        print(f"{f'scenes/s, {b} scenes one by one':<44}{v['one_by_one']:>12.3f}{1.0:>10.2f}")
        print(f"{f'scenes/s, {b} scenes as one batch':<44}{v['batched']:>12.3f}{v['batched'] / v['one_by_one']:>10.2f}")
    first = next(iter(variants.values()))["s_per_scene"]
    for name, v in variants.items():
        print(f"{'s/scene, ' + name:<44}{v['s_per_scene']:>12.3f}{v['s_per_scene'] / first:>10.2f}"
              f"   ({v['relationships_per_scene']:.1f} relationships)")
    old_ms = loops["ms_per_token"]["old loop"]
    for name, ms in loops["ms_per_token"].items():
        print(f"{'decode ms/token, ' + name:<44}{ms:>12.2f}{old_ms / ms:>10.2f}x faster")
    if "qwen2.5_0.5b_bf16" in report:
        q = report["qwen2.5_0.5b_bf16"]
        print(f"{'Qwen2.5-0.5B bf16: model.generate ms/token':<44}{q['generate_ms_per_token']:>12.1f}{1.0:>10.2f}")
        print(f"{'Qwen2.5-0.5B bf16: our grammar loop ms/token':<44}{q['ours_ms_per_token']:>12.1f}"
              f"{q['ours_ms_per_token'] / q['generate_ms_per_token']:>10.2f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=1, default=str))


if __name__ == "__main__":
    main()
