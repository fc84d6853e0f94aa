"""Dense class labels for the encoder's fine cells: which trained labels each 40 cm cell holds.

Why: the decoder learns thin wall items (doors, windows, pictures, curtains: 2-5 cm proud of
the wall) and small objects slowly from the JSON alone, one mention per room. A synthetic scan
knows the object of every sample, so every fine cell can be told which labels it holds; a
linear head on the cell's features (``GraphWriterModel.cell_class_head``) trained on that
makes the encoder tell a door from the wall behind it. Dataset scans without per-sample
objects simply have no such term.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from graphwrit3r.schemas import SceneGraph


def object_classes(graph: SceneGraph, class_names: Sequence[str]) -> np.ndarray:
    """Class index of each object id of ``graph`` (-1: a label outside ``class_names``)."""
    index = {name: k for k, name in enumerate(class_names)}
    classes = np.full(max((o.id for o in graph.objects), default=-1) + 1, -1, np.int64)
    for obj in graph.objects:
        classes[obj.id] = index.get(obj.label, -1)
    return classes


def voxel_classes(
    sample_voxel: np.ndarray, object_ids: np.ndarray, classes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Unique (voxel row, class) pairs: the classes of the objects whose samples lie in each kept voxel.

    ``sample_voxel`` is each sample's voxel row as voxelization left it (``EncoderInput.sample_voxel``);
    samples in voxels the budget dropped (-1), of unknown objects (-1) or of unknown classes are skipped.
    """
    object_ids = np.asarray(object_ids, np.int64)
    sample_voxel = np.asarray(sample_voxel, np.int64)
    known = (object_ids >= 0) & (object_ids < len(classes))
    sample_class = np.full(len(object_ids), -1, np.int64)
    sample_class[known] = classes[object_ids[known]]
    keep = (sample_class >= 0) & (sample_voxel >= 0)
    if not keep.any():
        empty = np.zeros(0, np.int64)
        return empty, empty
    n_classes = int(classes.max()) + 1
    pairs = np.unique(sample_voxel[keep] * n_classes + sample_class[keep])
    return pairs // n_classes, pairs % n_classes


def cell_class_targets(
    voxel_rows: np.ndarray, classes: np.ndarray, voxel_cell: torch.Tensor, num_cells: int, num_classes: int
) -> torch.Tensor:
    """[cells, classes] multi-hot: 1 where any voxel of the cell holds the class."""
    targets = torch.zeros((num_cells, num_classes), dtype=torch.float32, device=voxel_cell.device)
    if len(voxel_rows):
        cells = voxel_cell[torch.as_tensor(voxel_rows, dtype=torch.long, device=voxel_cell.device)]
        targets[cells, torch.as_tensor(classes, dtype=torch.long, device=voxel_cell.device)] = 1.0
    return targets
