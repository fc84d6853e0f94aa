"""Training step time with glibc's malloc defaults (baseline) vs ``keep_freed_memory`` (ours).

Both runs are the same ``graphwrit3r train`` command on the same scenes (the stage-3 CPU
config, started from the bundled checkpoint), one after the other; each reports seconds per
step over its steady-state steps (after ``--warmup``) and the share of its CPU time spent in
the kernel. Run: ``python bench/bench_train_step.py [--steps 40 --warmup 10 --rounds 1]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "model" / "training" / "configs" / "default-cpu-stage3.json"
BUNDLED = ROOT / "model" / "weights" / "default"
RESULTS = Path(__file__).parent / "results" / "bench_train_step.json"


def one_run(steps: int, warmup: int, default_malloc: bool) -> dict[str, float]:
    """Train ``steps`` steps in a child process; steady-state s/step and the child's CPU split."""
    with tempfile.TemporaryDirectory() as out:
        overrides = {"out_dir": out, "init_from": str(BUNDLED), "steps": steps, "log_every": 1,
                     "eval_every": 10**6, "save_every": 10**6}  # fmt: skip
        argv = [sys.executable, "-c", "import sys; from graphwrit3r.cli import main; sys.exit(main())",
                "train", "--config", str(CONFIG)]
        for key, value in overrides.items():
            argv += ["--set", f"{key}={json.dumps(value)}"]
        if default_malloc:
            argv.append("--default-malloc")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True, cwd=ROOT, timeout=3600)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        times = {}
        for line in (Path(out) / "metrics.jsonl").read_text().splitlines():
            record = json.loads(line)
            if "ce" in record:  # a training-step record (held-out records carry val_*)
                times[record["step"]] = record["time"]
    user = after.ru_utime - before.ru_utime
    system = after.ru_stime - before.ru_stime
    last = max(times)
    return {
        "s_per_step": (times[last] - times[warmup]) / (last - warmup),
        "kernel_share": system / (user + system),
        "wall_s": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=1, help="baseline/ours pairs; odd rounds run ours first")
    args = parser.parse_args()
    runs: dict[str, list[dict[str, float]]] = {"glibc defaults": [], "keep_freed_memory": []}
    for round_index in range(args.rounds):
        order = (True, False) if round_index % 2 == 0 else (False, True)  # alternate who runs first
        for default_malloc in order:
            name = "glibc defaults" if default_malloc else "keep_freed_memory"
            runs[name].append(one_run(args.steps, args.warmup, default_malloc=default_malloc))
    best = {name: min(r["s_per_step"] for r in rs) for name, rs in runs.items()}
    base = best["glibc defaults"]
    print(f"{'malloc':<18} {'s/step':>7} {'kernel %':>9} {'ratio':>6}")
    for name, rs in runs.items():
        kernel = 100 * min(r["kernel_share"] for r in rs)
        print(f"{name:<18} {best[name]:>7.2f} {kernel:>9.1f} {best[name] / base:>6.2f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"machine": platform.platform(), "args": vars(args), "runs": runs}, indent=1))


if __name__ == "__main__":
    main()
