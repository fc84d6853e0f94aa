"""Fixtures shared by the model tests: one tiny random checkpoint per session."""

from __future__ import annotations

import numpy as np
import pytest

from graphwrit3r.model.io.types import GaussianSplat, PointCloud


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory):
    from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

    return make_random_checkpoint(tmp_path_factory.mktemp("tiny") / "ckpt", seed=0)


@pytest.fixture(scope="session")
def tiny_writer(tiny_checkpoint):
    from graphwrit3r.model import GraphWriter

    return GraphWriter.from_pretrained(tiny_checkpoint, device="cpu")


def random_room(seed: int, n: int = 1500) -> PointCloud:
    """A cheap room-like cloud: a floor and two walls with random colours."""
    rng = np.random.default_rng(seed)
    size = rng.uniform(2.0, 5.0, 2)
    floor = np.c_[rng.random((n, 2)) * size, np.zeros(n)]
    wall = np.c_[rng.random(n) * size[0], np.zeros(n), rng.random(n) * 2.5]
    xyz = np.concatenate([floor, wall]).astype(np.float32) + rng.normal(0, 0.003, (2 * n, 3)).astype(np.float32)
    return PointCloud(xyz=xyz, rgb=rng.random((2 * n, 3)).astype(np.float32))


def splats_from(cloud: PointCloud, shift: float = 0.0) -> GaussianSplat:
    n = len(cloud)
    return GaussianSplat(
        xyz=cloud.xyz + np.float32(shift),
        rgb=cloud.rgb,
        opacity=np.full(n, 0.8, np.float32),
        scale=np.full((n, 3), 0.01, np.float32),
        quat=np.tile(np.array([1, 0, 0, 0], np.float32), (n, 1)),
    )
