"""Preparing a scan for the encoders: what each sample's voxel is after the voxel budget."""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.io.types import PointCloud
from graphwrit3r.model.preprocess.scene import prepare_scene


def test_the_prepared_scene_maps_every_sample_to_its_kept_voxel():
    rng = np.random.default_rng(0)
    xyz = rng.uniform(0, 2, (3000, 3)).astype(np.float32)
    scene = prepare_scene(PointCloud(xyz=xyz, rgb=rng.random(xyz.shape).astype(np.float32)), None,
                          cell_size=0.1, max_voxels=500, seed=0)
    rows = scene.point.sample_voxel
    kept = rows >= 0
    assert len(rows) == len(xyz) and 0 < kept.sum() < len(xyz)
    assert np.array_equal(scene.grid.to_cells(xyz[kept]), scene.point.grid_coord[rows[kept]])
