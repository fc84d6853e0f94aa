"""The network's fine cells: every input voxel knows its cell, per scene of a batch."""

from __future__ import annotations

import pytest
import torch

from graphwrit3r.model.checkpoint.factory import new_model
from graphwrit3r.model.network import CellTokens, fuse
from graphwrit3r.model.preprocess.scene import prepare_scene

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


# --- fusion ---


def _cells(coords, values):
    return CellTokens(torch.tensor(coords, dtype=torch.long), torch.tensor(values, dtype=torch.float32))


def test_both_modalities_average_colocated_and_drop_the_rest():
    point = _cells([[0, 0, 0], [0, 0, 1], [2, 0, 0]], [[1.0], [2.0], [3.0]])
    splat = _cells([[0, 0, 1], [2, 0, 0], [5, 5, 5]], [[4.0], [5.0], [6.0]])
    fused = fuse(point, splat)
    assert fused.coords.tolist() == [[0, 0, 1], [2, 0, 0]]
    assert fused.tokens.flatten().tolist() == [3.0, 4.0]


def test_one_modality_passes_through_unchanged():
    point = _cells([[0, 0, 0], [1, 2, 3]], [[1.0], [2.0]])
    assert fuse(point, None) is point
    assert fuse(None, point) is point


def test_disjoint_voxels_leave_nothing():
    point = _cells([[0, 0, 0]], [[1.0]])
    splat = _cells([[9, 9, 9]], [[2.0]])
    fused = fuse(point, splat)
    assert fused.coords.shape == (0, 3) and fused.tokens.shape == (0, 1)


def test_fine_token_details_are_averaged_with_their_tokens():
    coords_a = torch.tensor([[0, 0, 0], [1, 0, 0]])
    coords_b = torch.tensor([[1, 0, 0], [2, 0, 0]])
    a = CellTokens(coords_a, torch.tensor([[1.0], [2.0]]), detail=torch.tensor([[10.0, 0.0], [20.0, 2.0]]))
    b = CellTokens(coords_b, torch.tensor([[4.0], [6.0]]), detail=torch.tensor([[40.0, 4.0], [60.0, 6.0]]))
    fused = fuse(a, b)
    assert fused.coords.tolist() == [[1, 0, 0]]
    assert fused.tokens.tolist() == [[3.0]]
    assert fused.detail.tolist() == [[30.0, 3.0]]
