import os
import platform
import subprocess
import sys

import pytest

# Allocate, touch and free a 200 MB block; print how much of it is still resident afterwards.
SCRIPT = """
import sys
import numpy as np
from graphwrit3r.model.training.allocator import keep_freed_memory

def resident_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20

applied = keep_freed_memory() if sys.argv[1] == "tuned" else False
before = resident_mb()
block = np.ones(200 * 2**20, dtype=np.uint8)
del block
print(applied, round(resident_mb() - before))
"""

glibc_only = pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="mallopt settings are glibc's"
)


def run(mode: str, **env: str) -> tuple[bool, int]:
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, timeout=120,
        env={**os.environ, "OMP_NUM_THREADS": "1", **env},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    applied, kept = done.stdout.split()
    return applied == "True", int(kept)


@glibc_only
def test_freed_blocks_stay_in_the_process_only_when_tuned():
    applied, kept = run("tuned")
    assert applied and kept >= 150  # the 200 MB block is kept for the next step's tensors
    applied, kept = run("default")
    assert not applied and kept < 50  # glibc's default hands a block this large back at once


@glibc_only
def test_the_environment_can_switch_it_off():
    applied, kept = run("tuned", GRAPHWRIT3R_DEFAULT_MALLOC="1")
    assert not applied and kept < 50
