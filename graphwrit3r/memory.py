"""Give freed heap pages back to the OS (glibc only).

Tensors of varying shapes fragment glibc's per-thread arenas: a training run's RSS grew from
1.4 to 4 GiB in 10 minutes although live memory stayed flat, and ``malloc_trim`` brought it back.
The server calls this after each job, the trainer every few steps.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable


def _load_malloc_trim() -> Callable[[], None]:
    try:
        trim = ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):  # not glibc: nothing to do
        return lambda: None
    return lambda: trim(0) and None


release_free_memory = _load_malloc_trim()
