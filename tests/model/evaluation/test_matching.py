"""Object matching: IoU first, then centroid distance for what is left."""

from __future__ import annotations

import itertools

import numpy as np

from graphwrit3r.model.evaluation.matching import match_objects
from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import iou_matrix


def _box(x: float, y: float, z: float, sx: float, sy: float, sz: float) -> Box:
    return Box(center=(x, y, z), size=(sx, sy, sz), yaw=0.0)


def test_a_good_overlap_is_not_traded_for_two_slivers():
    # GT: a floor and a cabinet standing on it. Predictions: the floor (IoU ~0.8 with the GT
    # floor, a sliver with the cabinet) and a sofa that only grazes the GT floor.
    gt = [_box(2, 2, 0.0, 4, 4, 0.1), _box(3.5, 3.5, 0.05, 0.5, 0.5, 0.8)]
    pred = [_box(2, 2, 0.0, 3.8, 3.8, 0.1), _box(0.5, 0.5, 0.4, 1.8, 0.8, 0.8)]
    iou = iou_matrix(gt, pred)
    assert iou[0, 0] > 0.8 and 0 < iou[1, 0] < 0.05 and 0 < iou[0, 1] < 0.05 and iou[1, 1] == 0
    matching = match_objects(iou, gt, pred, max_center_distance=1.0)
    assert matching.gt_to_pred.tolist() == [0, -1]  # the cabinet is 3.6 m from the sofa: unmatched
    assert matching.pred_to_gt.tolist() == [0, -1]


def test_leftover_ground_truth_takes_a_free_prediction_by_distance():
    # A thin picture predicted 5 cm off the wall overlaps only the predicted wall, which the GT wall keeps.
    gt = [_box(0, 2, 1.5, 0.2, 4, 3), _box(0.1, 2, 1.5, 0.02, 0.6, 0.4)]
    pred = [_box(0, 2, 1.5, 0.2, 4, 3), _box(0.17, 2, 1.5, 0.02, 0.6, 0.4)]
    iou = iou_matrix(gt, pred)
    assert iou[1, 0] > 0 and iou[1, 1] == 0
    matching = match_objects(iou, gt, pred, max_center_distance=1.0)
    assert matching.gt_to_pred.tolist() == [0, 1]
    assert match_objects(iou, gt, pred, max_center_distance=0.05).gt_to_pred.tolist() == [0, -1]


def test_matching_maximises_summed_iou():
    rng = np.random.default_rng(0)
    for _ in range(5):
        gt = [_box(*rng.uniform(0, 2, 3), *rng.uniform(0.3, 1.5, 3)) for _ in range(5)]
        pred = [_box(*rng.uniform(0, 2, 3), *rng.uniform(0.3, 1.5, 3)) for _ in range(5)]
        iou = iou_matrix(gt, pred)
        matching = match_objects(iou, gt, pred, max_center_distance=0.0)
        pairs = [(g, p) for g, p in enumerate(matching.gt_to_pred.tolist()) if p >= 0]
        assert pairs and all(iou[g, p] > 0 for g, p in pairs)
        best = max(sum(iou[g, p] for g, p in enumerate(perm)) for perm in itertools.permutations(range(5)))
        assert abs(sum(iou[g, p] for g, p in pairs) - best) < 1e-12


def test_empty_inputs():
    assert match_objects(np.zeros((0, 2)), [], [_box(0, 0, 0, 1, 1, 1)] * 2, 1.0).num_matched == 0
    assert match_objects(np.zeros((2, 0)), [_box(0, 0, 0, 1, 1, 1)] * 2, [], 1.0).gt_to_pred.tolist() == [-1, -1]
