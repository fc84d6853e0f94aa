"""glibc malloc settings for CPU training: keep freed memory in the process instead of returning it.

Why: every training step allocates tensors of new shapes (rooms differ in voxel and token
counts). With glibc's defaults, large blocks are mapped for each step and handed back to the
kernel when freed, so the next step faults the same pages in and the kernel zeroes them again.
In one CPU training process the kernel took 27 % of all CPU time; after a restart with
these settings, 3-4 %. ``bench/bench_train_step.py`` (40 steps of the default config, each
order tried) measured 1.68-1.88 s per step against 1.87-2.27 s with the defaults (0.83-0.91x).
Training processes are long-lived and reach their peak in the first steps, so the memory kept
costs nothing later. The server does not use this: it trims after each job to keep its
resident size flat.
"""

from __future__ import annotations

import ctypes
import os

# mallopt parameter numbers from glibc's <malloc.h>
M_TRIM_THRESHOLD = -1
M_TOP_PAD = -2
M_MMAP_THRESHOLD = -3

MMAP_THRESHOLD_BYTES = 1 << 30  # blocks below 1 GiB come from the heap and are reused
TRIM_THRESHOLD_BYTES = 2**31 - 1  # never give the top of the heap back on free
TOP_PAD_BYTES = 1 << 30  # grow the heap in large steps (address space only until touched)

DISABLE_ENV = "GRAPHWRIT3R_DEFAULT_MALLOC"  # set to 1 to keep the C library's defaults


def keep_freed_memory() -> bool:
    """Apply the settings above to this process; False when not on glibc or disabled by env."""
    if os.environ.get(DISABLE_ENV, "") not in ("", "0"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False  # not a C library with mallopt (e.g. Windows)
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    settings = ((M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES), (M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES),
                (M_TOP_PAD, TOP_PAD_BYTES))  # fmt: skip
    return all(mallopt(param, value) == 1 for param, value in settings)
