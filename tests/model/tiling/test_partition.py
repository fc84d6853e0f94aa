"""The floor-plan partition: rooms cut at door openings, fixed tiles where no walls show."""

from __future__ import annotations

import numpy as np

from graphwrit3r.model.evaluation.rooms import polygon_iou
from graphwrit3r.model.tiling import PartitionConfig, partition_floor

from .conftest import plan_cloud, two_rooms


def _rect(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _best_iou(region_polygons, rect):
    return max(polygon_iou(p, _rect(*rect)) for p in region_polygons)


def test_two_rooms_are_cut_at_the_door():
    rooms, xyz = two_rooms(door_width=0.9)
    part = partition_floor(xyz)
    assert part.method == "rooms"
    assert len(part.regions) == 2
    polygons = [r.polygon for r in part.regions]
    for rect in rooms:
        assert _best_iou(polygons, rect) > 0.85
    assert {r.label for r in part.regions} == {"room"}


def test_an_opening_wider_than_a_door_joins_the_rooms():
    _, xyz = two_rooms(door_width=2.5)
    part = partition_floor(xyz)
    assert len(part.regions) == 1
    assert polygon_iou(part.regions[0].polygon, _rect(0, 0, 10, 4)) > 0.85


def test_three_rooms_along_a_corridor_and_low_furniture_does_not_cut():
    rooms = [(0, 0, 4, 4), (4, 0, 9, 4), (0, 4, 9, 5.5)]  # two rooms below a 1.5 m corridor
    doors = [(1.5, 3.9, 2.4, 4.1), (6.0, 3.9, 6.9, 4.1)]
    furniture = [(1.0, 1.0, 3.0, 2.0, 0.75), (5.0, 0.5, 8.0, 2.5, 0.45)]  # a table and a bed
    part = partition_floor(plan_cloud(rooms, doors, furniture=furniture))
    assert len(part.regions) == 3
    for rect in rooms:
        assert _best_iou([r.polygon for r in part.regions], rect) > 0.8


def test_crop_masks_hold_the_region_and_its_walls():
    rooms, xyz = two_rooms()
    part = partition_floor(xyz)
    masks = part.crop_masks(xyz, margin_m=0.35)
    left = int(np.argmin([r.polygon[:, 0].mean() for r in part.regions]))
    crop = xyz[masks[left]]
    assert crop[:, 0].max() < 5.5  # the shared wall and no further than the margin
    assert crop[:, 0].min() < 0.05  # its own outer wall is in
    walls = crop[crop[:, 2] > 1.5]
    assert len(walls) > 100
    # every sample of the scan is in some crop
    assert np.logical_or.reduce(masks).all()


def test_no_walls_falls_back_to_overlapping_tiles():
    rng = np.random.default_rng(1)
    n = 60_000
    xyz = np.c_[rng.uniform(0, 20, n), rng.uniform(0, 15, n), rng.normal(0, 0.003, n)].astype(np.float32)
    part = partition_floor(xyz, PartitionConfig(tile_m=8.0, tile_overlap_m=1.0))
    assert part.method == "tiles"
    assert len(part.regions) == 6  # 3 x 2 tiles of 8 m over 20 m x 15 m
    assert {r.label for r in part.regions} == {"tile"}
    union = np.logical_or.reduce([r.mask for r in part.regions])
    overlap = np.sum([r.mask for r in part.regions], axis=0) > 1
    assert overlap.any()
    assert union.sum() >= 0.98 * (20 * 15) / part.cell_m**2


def test_one_small_room_is_a_single_region():
    xyz = plan_cloud([(0, 0, 4, 3)])
    part = partition_floor(xyz)
    assert part.method == "single" and len(part.regions) == 1
    assert polygon_iou(part.regions[0].polygon, _rect(0, 0, 4, 3)) > 0.85
