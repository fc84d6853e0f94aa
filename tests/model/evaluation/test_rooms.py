"""Room-layer scores: polygon IoU against exact areas, one-to-one room matching."""

from __future__ import annotations

import pytest

from graphwrit3r.model.evaluation.rooms import polygon_area, polygon_iou, score_rooms

SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]


def test_polygon_iou_matches_exact_overlaps():
    shifted = [(1, 0), (3, 0), (3, 2), (1, 2)]  # half overlap: 2 / (4 + 4 - 2)
    assert polygon_iou(SQUARE, shifted) == pytest.approx(1 / 3, abs=0.01)
    assert polygon_iou(SQUARE, SQUARE) == pytest.approx(1.0, abs=0.01)
    assert polygon_iou(SQUARE, [(5, 5), (6, 5), (6, 6)]) == 0.0
    ell = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]  # concave: 3 m^2 inside the square
    assert polygon_area(ell) == pytest.approx(3.0)
    assert polygon_iou(SQUARE, ell) == pytest.approx(0.75, abs=0.01)


def test_score_rooms_matches_one_to_one():
    true = [SQUARE, [(2, 0), (5, 0), (5, 2), (2, 2)]]
    predicted = [[(2.1, 0), (5, 0), (5, 2), (2.1, 2)], [(0, 0), (1.9, 0), (1.9, 2), (0, 2)], [(9, 9), (10, 9), (10, 10)]]
    scores = score_rooms(true, predicted)
    assert scores.matched == 2 and scores.recall == 1.0
    assert not scores.count_correct
    assert scores.mean_iou == pytest.approx((0.95 + 2.9 / 3) / 2, abs=0.01)
    merged = score_rooms(true, [[(0, 0), (5, 0), (5, 2), (0, 2)]])  # two rooms found as one
    assert merged.matched == 1 and merged.recall == 0.5
