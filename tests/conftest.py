"""Fixtures shared by the top-level CLI tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from graphwrit3r.model.io import write_point_cloud_ply
from graphwrit3r.model.io.types import PointCloud


@pytest.fixture(scope="module")
def small_ply(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 200-point random scan: enough for the commands to read a file, too little to be slow."""
    rng = np.random.default_rng(0)
    path = tmp_path_factory.mktemp("scan") / "room.ply"
    write_point_cloud_ply(path, PointCloud(xyz=rng.random((200, 3), np.float32), rgb=rng.random((200, 3), np.float32)))
    return path
