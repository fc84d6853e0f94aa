"""One generated room, shared by the grounding tests (generating is the slow part)."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from graphwrit3r.model.synth import SynthConfig, SyntheticScene, generate_scene, scene_seed

LIGHT = SynthConfig(points_per_m2=150, min_points=8000, max_points=20000, make_gaussians=False)


@cache
def _room() -> SyntheticScene:
    return generate_scene(scene_seed("test", 2), replace(LIGHT, relation_set="3dssg"))


@pytest.fixture
def room() -> SyntheticScene:
    return _room()


def outdoor_blob(seed: int = 0, n: int = 20_000) -> np.ndarray:
    """Uneven ground with a few bushes: no floor plane, no walls."""
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 8.0
    ground = np.c_[xy, 0.3 * np.sin(xy[:, 0]) * np.cos(0.8 * xy[:, 1]) + 0.1 * rng.standard_normal(n)]
    bushes = [np.r_[rng.random(2) * 8.0, 0.8] + 0.6 * rng.standard_normal((1500, 3)) for _ in range(4)]
    return np.concatenate([ground, *bushes])
