"""Timing helpers and test rooms shared by the benchmark scripts (run as ``python bench/NAME.py``)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Fastest of ``repeats`` wall-clock runs, in seconds: the least disturbed by other load."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def best_of_turned(runs: dict[str, Callable[[], T]], rounds: int) -> tuple[dict[str, float], dict[str, T]]:
    """Fastest of ``rounds`` runs of each named function, the order turned each round, plus each one's last result.

    Why turned: whichever variant runs first or last in a round meets a colder or warmer machine;
    alternating the order gives every variant both positions.
    """
    best = dict.fromkeys(runs, float("inf"))
    results: dict[str, T] = {}
    for r in range(rounds):
        for name in list(runs)[:: 1 if r % 2 == 0 else -1]:
            start = time.perf_counter()
            results[name] = runs[name]()
            best[name] = min(best[name], time.perf_counter() - start)
    return best, results


def sample_rooms(count: int):
    """The first ``count`` synthetic test-split rooms (both modalities), the same in every benchmark."""
    from graphwrit3r.model.synth import generate_scene, scene_seed

    return [generate_scene(scene_seed("test", i)) for i in range(count)]
