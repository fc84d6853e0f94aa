"""The network's fine cells: every input voxel knows its cell, per scene of a batch."""

from __future__ import annotations

import pytest
import torch

from graphwrit3r.model.factory import new_model
from graphwrit3r.model.inputs import prepare_scene

from .conftest import random_room, splats_from


def test_each_voxel_maps_to_the_fine_cell_that_contains_it_in_every_scene_of_a_batch():
    model, _ = new_model("tiny", fine_tokens=True)
    scenes = [prepare_scene(random_room(seed), splats_from(random_room(seed)), cell_size=0.025, max_voxels=3000)
              for seed in (1, 2)]
    stride = model.point_backbone.config.total_stride // model.point_backbone.config.stride[-1]
    with torch.no_grad():
        encoded = model.encode(scenes)
    for scene, enc in zip(scenes, encoded, strict=True):
        for inputs, cells in ((scene.point, enc.point), (scene.splat, enc.splat)):
            assert cells.voxel_cell.shape == (len(inputs.grid_coord),)
            expected = torch.as_tensor(inputs.grid_coord, dtype=torch.long) // stride
            assert torch.equal(cells.coords[cells.voxel_cell], expected)


def test_a_cell_class_head_needs_fine_tokens():
    with pytest.raises(ValueError, match="fine tokens"):
        new_model("tiny", cell_class_head=True)
    model, _ = new_model("tiny", fine_tokens=True, cell_class_head=True)
    assert model.cell_class_head.out_features == len(model.config.trained_labels)
