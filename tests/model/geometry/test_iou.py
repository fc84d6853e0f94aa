import math

import numpy as np
import pytest

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import box_iou, clip_convex, iou_matrix, polygon_area


def monte_carlo_iou(a: Box, b: Box, n: int = 1_000_000, seed: int = 0) -> float:
    """IoU from uniform samples inside ``a``: the share inside ``b`` estimates |a & b| / |a|."""
    rng = np.random.default_rng(seed)
    local = rng.uniform(-0.5, 0.5, size=(n, 3)) * np.asarray(a.size)
    c, s = math.cos(a.yaw), math.sin(a.yaw)
    world = np.stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1], local[:, 2]], axis=1)
    inter = a.volume * float(b.contains(world + np.asarray(a.center)).mean())
    return inter / (a.volume + b.volume - inter)


CASES = [
    (Box((0, 0, 0), (1, 1, 1), 0.0), Box((0, 0, 0), (1, 1, 1), math.pi / 4)),
    (Box((0, 0, 0), (2.0, 0.5, 1), 0.3), Box((0.4, 0.2, 0.2), (1.0, 1.5, 0.7), -1.1)),
    (Box((1, 1, 1), (1.2, 0.8, 0.6), 2.5), Box((1.3, 0.9, 1.2), (0.9, 0.9, 0.9), 0.7)),
    (Box((0, 0, 0), (3.0, 0.4, 2.0), 1.0), Box((0, 0, 0.5), (0.4, 3.0, 2.0), 1.0 + math.pi / 3)),
]


@pytest.mark.parametrize(("a", "b"), CASES)
def test_iou_matches_monte_carlo_within_one_percent(a, b):
    exact = box_iou(a, b)
    estimate = monte_carlo_iou(a, b)
    assert exact > 0.05
    assert abs(exact - estimate) <= 0.01 * exact


def test_unit_square_rotated_45_degrees_has_analytic_iou():
    # The overlap is a regular octagon of area 2*sqrt(2) - 2.
    inter = 2 * math.sqrt(2) - 2
    iou = box_iou(*CASES[0])
    assert iou == pytest.approx(inter / (2 - inter), rel=1e-9)


def test_iou_is_symmetric_bounded_and_one_for_identical():
    a, b = CASES[1]
    assert box_iou(a, b) == pytest.approx(box_iou(b, a), rel=1e-12)
    assert box_iou(a, a) == pytest.approx(1.0)
    assert 0 <= box_iou(a, b) <= 1


def test_disjoint_in_z_or_xy_is_zero_and_containment_is_volume_ratio():
    a = Box((0, 0, 0), (1, 1, 1))
    assert box_iou(a, Box((0, 0, 1.5), (1, 1, 1))) == 0.0
    assert box_iou(a, Box((5, 0, 0), (1, 1, 1), 0.4)) == 0.0
    inner = Box((0.1, 0, 0), (0.5, 0.5, 0.5), 0.9)
    assert box_iou(a, inner) == pytest.approx(0.125)


def test_yaw_by_pi_gives_the_same_box():
    a = Box((0.3, 0.1, 0), (1.4, 0.6, 1), 0.2)
    assert box_iou(a, Box(a.center, a.size, 0.2 + math.pi)) == pytest.approx(1.0)


def test_iou_matrix_equals_pairwise_iou():
    rows = [a for a, _ in CASES]
    cols = [b for _, b in CASES] + [Box((50, 50, 0), (1, 1, 1))]
    matrix = iou_matrix(rows, cols)
    for i, a in enumerate(rows):
        for j, b in enumerate(cols):
            assert matrix[i, j] == pytest.approx(box_iou(a, b), abs=1e-12)
    assert iou_matrix([], cols).shape == (0, len(cols))


def test_clip_of_separate_squares_is_empty():
    sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    far = [(x + 3, y) for x, y in sq]
    assert clip_convex(sq, far) == []
    assert polygon_area(clip_convex(sq, sq)) == pytest.approx(1.0)
