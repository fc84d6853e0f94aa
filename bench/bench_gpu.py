"""GPU benchmark: the SpatialLM-1.1-shaped model (random weights) on one room, per stage, and batch throughput.

Usage: ``python bench/bench_gpu.py [--voxels 100000] [--tokens 256] [--out DIR]`` on a GPU machine
(bf16 there); ``--tiny`` runs the same code on CPU with the tiny shape in seconds (the test keeps
it from rotting).

* one room of ``--voxels`` occupied cells through the Sonata-sized encoder + Qwen2.5-0.5B-shaped
  decoder: voxelize, encode, project, prefill, and decode ms/token with our grammar loop against
  HF ``model.generate`` (greedy, the same prompt embeddings, as many new tokens as ours emitted:
  the same forwards without the grammar or our static cache);
* the bundled model (a tiny random one with ``--tiny`` or when none is bundled): scenes/s decoded
  as one batch of 1, 4 and 16 synthetic test rooms.
Prints a table and writes ``bench_gpu.json`` under ``--out`` (default ``bench/results``).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from graphwrit3r.model import GraphWriter
from graphwrit3r.model.checkpoint.factory import new_model
from graphwrit3r.model.checkpoint.store import default_model_dir
from graphwrit3r.model.generation.decoding import DecodeRequest, decode
from graphwrit3r.model.io import PointCloud
from graphwrit3r.schemas import GenerateOptions

RESULTS = Path(__file__).resolve().parent / "results"


def synchronize(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def room_with_voxels(voxels: int, cell: float, seed: int = 0) -> PointCloud:
    """One point in each of ``voxels`` distinct grid cells spread over a floor and two walls."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(voxels / 3))) + 1
    index = rng.choice(3 * side * side, size=voxels, replace=False)
    face, u, v = index // (side * side), index % side, (index // side) % side
    zero = np.zeros_like(u)
    cells = np.where((face == 0)[:, None], np.c_[u, v, zero],
                     np.where((face == 1)[:, None], np.c_[u, zero, v + 1], np.c_[zero, u + 1, v + 1]))
    xyz = ((cells + 0.5) * cell).astype(np.float32)
    return PointCloud(xyz=xyz, rgb=rng.random(xyz.shape, dtype=np.float32))


def timed(fn, device: torch.device):
    synchronize(device)
    start = time.perf_counter()
    out = fn()
    synchronize(device)
    return out, time.perf_counter() - start


@torch.inference_mode()
def full_size_room(size: str, voxels: int, tokens: int, device: torch.device, dtype: torch.dtype) -> dict:
    """Per-stage seconds of one room through a random model of ``size``; ours vs HF generate per token."""
    model, tokenizer = new_model(size, seed=0, max_input_voxels=max(voxels, 1))
    model = model.to(device=device, dtype=dtype).eval()
    writer = GraphWriter(model, tokenizer)
    cloud = room_with_voxels(voxels, writer.config.cell_size)
    writer.warmup()
    prepared, t_vox = timed(lambda: writer.prepare(cloud, None), device)
    encoded, t_enc = timed(lambda: model.encode([prepared])[0], device)
    projected, t_proj = timed(lambda: model.project(encoded), device)
    prompt = writer.prompt.embeds(model, projected)
    # Random weights close the JSON after a few tokens; long labels keep ours decoding for ``tokens``.
    options = GenerateOptions(max_new_tokens=tokens, max_objects=1000, open_vocabulary=True)

    def ours():
        result = None
        for item in decode(model.llm, writer.grammar_tokenizer, [DecodeRequest(prompt, options)],
                           pad_token_id=writer.config.pad_token_id):
            if isinstance(item, tuple):
                result = item[1]
        return result

    result, t_ours = timed(ours, device)
    _, t_prefill = timed(lambda: model.llm(inputs_embeds=prompt[None]), device)
    emitted = max(result.tokens, 1)

    def hf_generate():
        return model.llm.generate(inputs_embeds=prompt[None], max_new_tokens=emitted, min_new_tokens=emitted,
                                  do_sample=False, pad_token_id=writer.config.pad_token_id,
                                  attention_mask=torch.ones(1, prompt.shape[0], dtype=torch.long, device=device))

    _, t_hf = timed(hf_generate, device)
    return {
        "voxels": int(len(prepared.point.grid_coord)) if prepared.point is not None else 0,
        "prompt_tokens": int(prompt.shape[0]),
        "tokens": result.tokens,
        "seconds": {"voxelize": t_vox, "encode": t_enc, "project": t_proj, "prefill": t_prefill,
                    "decode_ours": t_ours, "decode_hf_generate": t_hf},
        "ms_per_token": {"ours": (t_ours - t_prefill) * 1000 / emitted, "hf_generate": (t_hf - t_prefill) * 1000 / emitted},
        "end_to_end_s": t_vox + t_enc + t_proj + t_ours,
    }


def bundled_writer(tiny: bool, device: torch.device) -> GraphWriter:
    if not tiny and (default_model_dir() / "config.json").exists():
        return GraphWriter.from_pretrained(None, device=str(device))
    from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

    return GraphWriter.from_pretrained(make_random_checkpoint(Path(tempfile.mkdtemp()) / "tiny"), device=str(device))


def batch_throughput(writer: GraphWriter, batches: list[int], max_new_tokens: int, device: torch.device) -> dict:
    from timing import sample_rooms

    rooms = sample_rooms(max(batches))
    options = GenerateOptions(max_new_tokens=max_new_tokens)
    writer.warmup()
    out = {}
    for b in batches:
        requests = [{"point_cloud": r.point_cloud, "options": options} for r in rooms[:b]]
        _, seconds = timed(lambda requests=requests: writer.generate_batch(requests), device)
        out[b] = {"seconds": seconds, "scenes_per_s": b / seconds}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="CPU, tiny shape, small room: a smoke run")
    parser.add_argument("--voxels", type=int, default=100_000)
    parser.add_argument("--tokens", type=int, default=256)
    parser.add_argument("--batches", default="1,4,16")
    parser.add_argument("--batch-tokens", type=int, default=2048)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    device = torch.device("cpu" if args.tiny else args.device)
    dtype = torch.bfloat16 if device.type == "cuda" else torch.float32
    size = "tiny" if args.tiny else "qwen2.5-0.5b"
    card = torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu"
    room = full_size_room(size, args.voxels, args.tokens, device, dtype)
    batches = [int(b) for b in args.batches.split(",")]
    throughput = batch_throughput(bundled_writer(args.tiny, device), batches, args.batch_tokens, device)
    report = {"device": card, "dtype": str(dtype), "shape": size, "room": room, "bundled_batches": throughput}
    print(f"{size} ({card}, {dtype}): {room['voxels']:,} voxels, prompt {room['prompt_tokens']} tokens, "
          f"{room['tokens']} decoded")
    for stage, seconds in room["seconds"].items():
        print(f"{'stage ' + stage + ' s':<40}{seconds:>10.3f}")
    hf = room["ms_per_token"]["hf_generate"]
    for name, ms in room["ms_per_token"].items():
        print(f"{'decode ms/token, ' + name:<40}{ms:>10.2f}{ms / hf:>8.2f}")
    one = throughput[batches[0]]["scenes_per_s"]
    for b, v in throughput.items():
        print(f"{f'bundled model, batch {b}, scenes/s':<40}{v['scenes_per_s']:>10.3f}{v['scenes_per_s'] / one:>8.2f}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_gpu.json").write_text(json.dumps(report, indent=1))
    return report


if __name__ == "__main__":
    main()
