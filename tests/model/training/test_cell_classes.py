"""Dense cell labels: object ids -> classes -> kept voxels -> fine cells."""

from __future__ import annotations

import numpy as np
import torch

from graphwrit3r.model.io.voxelize import GridSpec, voxelize
from graphwrit3r.model.training.cell_classes import cell_class_targets, object_classes, voxel_classes
from graphwrit3r.schemas import SceneGraph, SceneObject


def _graph() -> SceneGraph:
    box = {"center": (0.5, 0.5, 0.5), "size": (1, 1, 1), "yaw": 0.0}
    return SceneGraph(objects=[SceneObject(id=0, label="wall", **box), SceneObject(id=1, label="door", **box),
                               SceneObject(id=2, label="spaceship", **box)])


def test_object_classes_index_the_vocabulary_and_mark_unknown_labels():
    classes = object_classes(_graph(), ["floor", "door", "wall"])
    assert classes.tolist() == [2, 1, -1]


def test_voxel_classes_pair_each_kept_voxel_with_the_classes_of_its_samples():
    grid = GridSpec(origin=(0.0, 0.0, 0.0), cell_size=1.0)
    xyz = np.array([[0.1, 0.1, 0.1], [0.9, 0.2, 0.3],  # voxel (0,0,0): wall and door
                    [1.5, 0.5, 0.5],  # voxel (1,0,0): door
                    [1.6, 0.5, 0.5],  # voxel (1,0,0): a floater (-1)
                    [2.5, 0.5, 0.5],  # voxel (2,0,0): dropped by the budget
                    [0.5, 1.5, 0.5],  # voxel (0,1,0): the unknown label
                    [0.5, 0.5, 1.5],  # voxel (0,0,1): wall, twice
                    [0.6, 0.6, 1.6]])
    ids = np.array([0, 1, 1, -1, 0, 2, 0, 0])
    vox = voxelize(xyz, np.zeros((len(xyz), 1), np.float32), grid)
    kept = [0, 1, 2, 3]  # lexicographic rows (0,0,0) (0,0,1) (0,1,0) (1,0,0); row 4, (2,0,0), is dropped
    remap = np.full(len(vox), -1)
    remap[kept] = np.arange(len(kept))
    rows, classes = voxel_classes(remap[vox.inverse], ids, np.array([2, 1, -1]))
    assert sorted(zip(rows.tolist(), classes.tolist(), strict=True)) == [(0, 1), (0, 2), (1, 2), (3, 1)]


def test_voxel_classes_of_a_scan_with_no_known_object_are_empty():
    rows, classes = voxel_classes(np.array([0, 0]), np.array([-1, -1]), np.array([0]))
    assert rows.size == 0 and classes.size == 0


def test_cell_targets_are_the_union_of_their_voxels_classes():
    voxel_cell = torch.tensor([0, 0, 1, 2])  # voxels 0 and 1 share cell 0
    targets = cell_class_targets(np.array([0, 1, 1, 3]), np.array([2, 0, 2, 1]), voxel_cell, num_cells=3, num_classes=4)
    expected = torch.zeros(3, 4)
    expected[0, [0, 2]] = 1
    expected[2, 1] = 1
    assert torch.equal(targets, expected)
