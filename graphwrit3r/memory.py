"""Give freed heap pages back to the OS (glibc only).

Tensors of varying shapes fragment glibc's per-thread arenas: a training run's RSS grew from
1.4 to 4 GiB in 10 minutes although live memory stayed flat, and ``malloc_trim`` brought it back.
The server calls this after each job, the trainer every few steps.
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Callable


def _load_malloc_trim() -> Callable[[], None]:
    try:
        trim = ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):  # not glibc: nothing to do
        return lambda: None
    return lambda: trim(0) and None


release_free_memory = _load_malloc_trim()

M_MMAP_THRESHOLD = -3
LARGE_BLOCK_BYTES = 1 << 20


def map_large_blocks(threshold: int = LARGE_BLOCK_BYTES) -> None:
    """Serve blocks of ``threshold`` bytes or more by ``mmap`` (glibc only), a fixed threshold.

    glibc raises its mmap threshold to the size of each large block freed, up to 32 MiB, so
    after one big read later buffers of up to 32 MiB come from the thread arenas: growing one then
    copies it within the arena and the old copy stays resident until a trim. A server reading
    several uploads at once then peaked near twice its read budget; mapped blocks grow by
    ``mremap`` and go back to the OS the moment they are freed.
    """
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").mallopt(M_MMAP_THRESHOLD, threshold)
