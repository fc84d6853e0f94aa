"""Splats of a generated room: floaters hang near the surfaces and turn with the room."""

from __future__ import annotations

import math

import numpy as np

from graphwrit3r.model.preprocess.wall_alignment import turn_about_z, wrap_quarter_turn

from .conftest import light_scenes


def test_floaters_stay_near_the_room_when_it_is_turned():
    """In the room's own frame almost no floater lies beyond its box grown by 50 cm.

    Generator version 1 spread floaters over the world-axis box around the room: a room turned well
    away from the axes then had up to 44 % of them outside, which told the model how it was turned.
    """
    turned = 0
    for scene in light_scenes():
        floor = next(o for o in scene.graph.objects if o.label == "floor")
        turn = abs(wrap_quarter_turn(floor.yaw))
        floaters = scene.gaussians.xyz[scene.splat_object_ids == -1]
        assert len(floaters) > 0
        local = turn_about_z(floaters - np.asarray(floor.center, np.float32), -floor.yaw)[:, :2]
        half = np.asarray(floor.size[:2]) / 2 + 0.5
        outside = (np.abs(local) > half).any(axis=1).mean()
        assert outside < 0.05, (scene.name, math.degrees(turn), outside)
        turned += turn > math.radians(10)
    assert turned >= 2, "the check needs rooms turned well away from the axes"
