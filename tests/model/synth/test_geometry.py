import math

import numpy as np
import pytest

from graphwrit3r.model.geometry.box import Box, box_overlap_depth, footprint_gap
from graphwrit3r.model.synth.geometry import fold_symmetric_yaw


@pytest.mark.parametrize("yaw", np.linspace(-7, 7, 29))
@pytest.mark.parametrize("period", [math.pi / 2, math.pi, 2 * math.pi])
def test_fold_symmetric_yaw_describes_the_same_box(yaw, period):
    size = (2.0, 1.0, 0.5)
    folded, fsize = fold_symmetric_yaw(float(yaw), size, period)
    assert -period / 2 - 1e-9 < folded <= period / 2 + 1e-9
    assert -math.pi < folded <= math.pi
    a, b = Box((0, 0, 0), size, float(yaw)), Box((0, 0, 0), fsize, folded)
    ca, cb = a.corners_xy(), b.corners_xy()
    # same corner set
    d = np.linalg.norm(ca[:, None] - cb[None], axis=-1).min(axis=1)
    assert d.max() < 1e-9


def test_half_period_puts_longer_side_first():
    _, size = fold_symmetric_yaw(0.3, (0.5, 1.5, 1.0), math.pi)
    assert size[0] >= size[1]


def test_footprint_gap_of_separated_and_overlapping_boxes():
    a = Box((0, 0, 0.5), (1, 1, 1), 0.0)
    assert footprint_gap(a, Box((2.0, 0, 0.5), (1, 1, 1), 0.0)) == pytest.approx(1.0)
    assert footprint_gap(a, Box((0.5, 0.5, 0.5), (1, 1, 1), 0.7)) == 0.0
    rotated = Box((3.0, 0, 0.5), (1, 1, 1), math.pi / 4)
    assert footprint_gap(a, rotated) == pytest.approx(3.0 - 0.5 - math.sqrt(0.5))


def test_overlap_depth_signs():
    wall = Box((0, -0.05, 1.0), (4, 0.1, 2), 0.0)
    assert box_overlap_depth(Box((0, 0.0, 1.0), (1, 0.06, 2), 0.0), wall) == pytest.approx(0.03)
    assert box_overlap_depth(Box((0, 0.06, 1.0), (1, 0.04, 1), 0.0), wall) == pytest.approx(-0.04)
