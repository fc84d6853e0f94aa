"""upright_scans: gravity first, then the walls found on the gravity-turned scans, applied to both modalities."""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.preprocess.gravity import scan_gravity
from graphwrit3r.model.preprocess.upright import upright_scans
from graphwrit3r.model.preprocess.wall_alignment import scan_wall_alignment
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas.options import UpAxis


def test_upright_is_gravity_then_walls_for_both_scans():
    scene = generate_scene(scene_seed("test", 3), SynthConfig(min_points=4000, max_points=6000, min_splats=4000, max_splats=6000))
    y_up = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], np.float32)  # z-up file written y-up
    cloud = type(scene.point_cloud)(xyz=scene.point_cloud.xyz @ y_up.T, rgb=scene.point_cloud.rgb)
    splats = scene.gaussians
    up = upright_scans(cloud, splats, UpAxis.Y, align_walls=True, seed=1)
    gravity = scan_gravity(cloud, splats, UpAxis.Y, seed=1)
    turned = gravity.point_cloud(cloud), gravity.gaussians(splats)
    walls = scan_wall_alignment(*turned, seed=1)
    np.testing.assert_array_equal(up.point_cloud.xyz, walls.point_cloud(turned[0]).xyz)
    np.testing.assert_array_equal(up.gaussians.xyz, walls.gaussians(turned[1]).xyz)
    assert not up.gravity.is_identity
    assert up.point_cloud.xyz[:, 2].min() > -0.5  # the floor is at the bottom again, not a wall


def test_without_wall_alignment_only_gravity_turns_the_scan():
    scene = generate_scene(scene_seed("test", 3), SynthConfig(min_points=2000, max_points=3000, make_gaussians=False))
    up = upright_scans(scene.point_cloud, None, UpAxis.Z, align_walls=False)
    assert up.gaussians is None and up.gravity.is_identity
    np.testing.assert_array_equal(up.point_cloud.xyz, scene.point_cloud.xyz)
