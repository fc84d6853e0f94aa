"""Scans turned so gravity points along -z and their walls run along x and y, before any framing.

The writer does this once per room and the tiling path once per floor (before partitioning), so
both hold the same two transforms to map what they decode back to the input frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.schemas.options import UpAxis

from .gravity import scan_gravity
from .rigid import RigidTransform
from .wall_alignment import WallAlignment, scan_wall_alignment


@dataclass
class UprightScans:
    point_cloud: PointCloud | None
    gaussians: GaussianSplat | None
    gravity: RigidTransform
    wall_alignment: WallAlignment


def upright_scans(point_cloud: PointCloud | None, gaussians: GaussianSplat | None, up_axis: UpAxis = UpAxis.Z,
                  align_walls: bool = True, seed: int = 0) -> UprightScans:
    """Gravity first (``gravity.py``), then the walls (``wall_alignment.py``), on the gravity-turned scans."""
    gravity = scan_gravity(point_cloud, gaussians, up_axis, seed=seed)
    point_cloud = None if point_cloud is None else gravity.point_cloud(point_cloud)
    gaussians = None if gaussians is None else gravity.gaussians(gaussians)
    walls = scan_wall_alignment(point_cloud, gaussians, seed=seed) if align_walls else WallAlignment()
    return UprightScans(
        None if point_cloud is None else walls.point_cloud(point_cloud),
        None if gaussians is None else walls.gaussians(gaussians),
        gravity,
        walls,
    )
