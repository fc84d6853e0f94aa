"""Ground-truth boxes in the ``observed`` convention: the tight box of what the scan saw of each object.

Real annotations box an object's observed surface, so a model trained on built boxes (walls behind
their face, floors below it) can never match them. Boxes are measured from both modalities' samples
together, after every scan imperfection that removes or adds samples of an object and before the
gravity tilt (the graph stays gravity-aligned). See ``schemas/box_convention.py``.
"""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.schemas.box_convention import MIN_BOX_EXTENT_M, MIN_OBSERVED_SAMPLES
from graphwrit3r.schemas.graph import SceneGraph


def observed_graph(graph: SceneGraph, samples: list[tuple[np.ndarray, np.ndarray]]) -> SceneGraph:
    """``graph`` with each object's box replaced by the tight box of its samples (xyz [N, 3], object ids [N])."""
    xyz = np.concatenate([np.asarray(p, np.float64).reshape(-1, 3) for p, _ in samples] or [np.zeros((0, 3))])
    ids = np.concatenate([np.asarray(i, np.int64).reshape(-1) for _, i in samples] or [np.zeros(0, np.int64)])
    order = np.argsort(ids, kind="stable")
    xyz, ids = xyz[order], ids[order]
    objects = []
    for obj in graph.objects:
        lo, hi = np.searchsorted(ids, obj.id, "left"), np.searchsorted(ids, obj.id, "right")
        if hi - lo < MIN_OBSERVED_SAMPLES:
            objects.append(obj)  # barely seen: nothing better than the built box says where it is
            continue
        box = Box.tight(xyz[lo:hi], obj.yaw, MIN_BOX_EXTENT_M)
        objects.append(obj.model_copy(update={
            "center": tuple(round(v, 4) for v in box.center),
            "size": tuple(max(round(v, 4), 1e-4) for v in box.size),
        }))
    return graph.model_copy(update={"objects": objects})


__all__ = ["observed_graph"]
