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


def turned_times(runs: dict[str, Callable[[], T]], rounds: int,
                 clock: Callable[[], float] = time.perf_counter) -> tuple[dict[str, list[float]], dict[str, T]]:
    """Every round's seconds of each named function, the order turned each round, plus each one's last result.

    ``clock`` may be ``time.process_time`` on a loaded machine: CPU seconds (user and system)
    leave out the time the process waits for a core, which wall-clock rounds mostly measure there.

    Why turned: whichever variant runs first or last in a round meets a colder or warmer machine;
    alternating the order gives every variant both positions. Round ``r`` of every list ran
    back to back, so ratios taken within a round share that round's load.
    """
    times: dict[str, list[float]] = {name: [] for name in runs}
    results: dict[str, T] = {}
    for r in range(rounds):
        for name in list(runs)[:: 1 if r % 2 == 0 else -1]:
            start = clock()
            results[name] = runs[name]()
            times[name].append(clock() - start)
    return times, results


def best_of_turned(runs: dict[str, Callable[[], T]], rounds: int) -> tuple[dict[str, float], dict[str, T]]:
    """Fastest of ``rounds`` turned runs of each named function (see ``turned_times``), plus each one's last result."""
    times, results = turned_times(runs, rounds)
    return {name: min(seconds) for name, seconds in times.items()}, results


def sample_rooms(count: int):
    """The first ``count`` synthetic test-split rooms (both modalities), the same in every benchmark."""
    from graphwrit3r.model.synth import generate_scene, scene_seed

    return [generate_scene(scene_seed("test", i)) for i in range(count)]
