"""One-to-one assignment of predicted objects to ground-truth objects.

Why two stages: box overlap is the natural evidence that a prediction is "that" object, so
the first stage is Hungarian matching that maximises the summed 3D IoU; a pair that does not
overlap is never made there. Ground truth still unmatched after it (a thin picture predicted
a few cm off the wall, or an object whose only overlapping prediction went to a better
match) is then matched by centroid distance among the predictions still free, so such
matches never take a prediction from an overlap match. Pairs farther apart than
``max_center_distance`` are never matched.

Why not one Hungarian on ``1 - IoU`` with forbidden non-overlapping pairs: that maximises the
*number* of overlapping pairs first, so it trades a floor matched at IoU 0.8 for two matches
at IoU 0.001 (floor to sofa, cabinet to floor) whenever that makes one more pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from graphwrit3r.model.geometry.iou import center_distances

_FORBIDDEN = 1e6


@dataclass(frozen=True)
class Matching:
    """``gt_to_pred[g]`` is the index of the prediction matched to ground truth ``g``, or -1."""

    gt_to_pred: np.ndarray  # [n_gt] int
    pred_to_gt: np.ndarray  # [n_pred] int
    iou: np.ndarray  # [n_gt, n_pred] the IoU matrix the matching used

    @property
    def num_matched(self) -> int:
        return int((self.gt_to_pred >= 0).sum())


def match_objects(iou: np.ndarray, gt_boxes, pred_boxes, max_center_distance: float | None) -> Matching:
    """Hungarian matching on IoU; ground truth left over goes by centroid distance to predictions left over."""
    n_gt, n_pred = iou.shape
    gt_to_pred = np.full(n_gt, -1, dtype=np.int64)
    pred_to_gt = np.full(n_pred, -1, dtype=np.int64)
    if n_gt == 0 or n_pred == 0:
        return Matching(gt_to_pred, pred_to_gt, iou)
    rows, cols = linear_sum_assignment(-iou)
    for g, p in zip(rows, cols, strict=True):
        if iou[g, p] > 0:
            gt_to_pred[g] = p
            pred_to_gt[p] = g
    free_gt = np.nonzero(gt_to_pred < 0)[0]
    free_pred = np.nonzero(pred_to_gt < 0)[0]
    if len(free_gt) == 0 or len(free_pred) == 0:
        return Matching(gt_to_pred, pred_to_gt, iou)
    dist = center_distances([gt_boxes[i] for i in free_gt], [pred_boxes[j] for j in free_pred])
    allowed = np.ones_like(dist, dtype=bool) if max_center_distance is None else dist <= max_center_distance
    cost = np.where(allowed, dist, _FORBIDDEN)
    rows, cols = linear_sum_assignment(cost)
    for r, c in zip(rows, cols, strict=True):
        if allowed[r, c]:
            gt_to_pred[free_gt[r]] = free_pred[c]
            pred_to_gt[free_pred[c]] = free_gt[r]
    return Matching(gt_to_pred, pred_to_gt, iou)


def detection_true_positives(iou: np.ndarray, threshold: float, same_class: np.ndarray | None = None) -> int:
    """Hungarian matching on IoU (optionally only within a class); matches at ``IoU >= threshold`` count.

    This is SpatialLM's per-scene protocol: one-to-one assignment maximising IoU, then a
    threshold on the assigned pairs.
    """
    return int(detection_matches(iou, threshold, same_class).sum())


def detection_matches(iou: np.ndarray, threshold: float, same_class: np.ndarray | None = None) -> np.ndarray:
    """Per prediction (column of ``iou``): whether :func:`detection_true_positives` counts it."""
    hits = np.zeros(iou.shape[1] if iou.ndim == 2 else 0, dtype=bool)
    if iou.size == 0:
        return hits
    score = iou if same_class is None else np.where(same_class, iou, 0.0)
    rows, cols = linear_sum_assignment(-score)
    hits[cols] = score[rows, cols] >= threshold - 1e-12
    return hits
