"""Box.tight: the observed box convention's measuring step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graphwrit3r.model.geometry.box import Box


@pytest.mark.parametrize("yaw", [0.0, 0.4, -2.0, math.pi / 2])
def test_tight_box_holds_every_point_and_touches_each_face(yaw):
    rng = np.random.default_rng(0)
    local = rng.uniform([-0.6, -0.2, 0.0], [0.6, 0.2, 0.8], (500, 3))
    c, s = math.cos(yaw), math.sin(yaw)
    world = np.stack([c * local[:, 0] - s * local[:, 1] + 2.0, s * local[:, 0] + c * local[:, 1] - 1.0,
                      local[:, 2]], axis=1)
    box = Box.tight(world, yaw)
    assert box.yaw == yaw
    grown = Box(box.center, tuple(v + 1e-9 for v in box.size), yaw)
    assert grown.contains(world).all()
    extent = local.max(axis=0) - local.min(axis=0)
    assert np.allclose(box.size, extent, atol=1e-9)  # tight: no slack on any axis


def test_flat_points_grow_symmetrically_to_the_minimum_extent():
    wall = np.array([[0.0, 1.0, 0.0], [3.0, 1.0, 0.0], [0.0, 1.0, 2.5], [3.0, 1.0, 2.5]])
    box = Box.tight(wall, 0.0, min_extent=0.05)
    assert box.size == pytest.approx((3.0, 0.05, 2.5))
    assert box.center == pytest.approx((1.5, 1.0, 1.25))  # centred on the visible face


def test_tight_box_of_nothing_is_an_error():
    with pytest.raises(ValueError, match="at least one point"):
        Box.tight(np.zeros((0, 3)), 0.0)
