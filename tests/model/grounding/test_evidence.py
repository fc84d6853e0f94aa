"""Object evidence on hand-made scans: observed boxes score high, boxes in empty space zero."""

import numpy as np
import pytest

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.grounding.evidence import (
    MAX_PATCHES,
    OBSERVED_FACES,
    PATCH_SIZE,
    SHELL_SHARE,
    SUPPORT_BAND,
    SUPPORT_MIN_HEIGHT,
    ScanCells,
    evidence_score,
    object_evidence,
)

CELL = 0.025


def _cells(xyz: np.ndarray) -> ScanCells:
    keys, counts = np.unique(np.floor(xyz / CELL).astype(np.int64), axis=0, return_counts=True)
    return ScanCells((keys + 0.5) * CELL, counts, CELL)


def _box_surface(box: Box, faces=range(6), n=4000, seed=0) -> np.ndarray:
    """Points on the chosen faces (0/1: +-x, 2/3: +-y, 4/5: +-z) of ``box``."""
    rng = np.random.default_rng(seed)
    half = np.asarray(box.size) / 2
    out = []
    for face in faces:
        axis, sign = face // 2, 1 - 2 * (face % 2)
        local = rng.uniform(-half, half, (n, 3))
        local[:, axis] = sign * half[axis]
        out.append(local)
    local = np.concatenate(out)
    c, s = np.cos(box.yaw), np.sin(box.yaw)
    world = np.c_[c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1], local[:, 2]]
    return world + np.asarray(box.center)


CABINET = Box((2.0, 3.0, 0.5), (1.0, 0.5, 1.0), 0.4)


def test_a_fully_observed_box_has_full_evidence():
    samples = _box_surface(CABINET)
    cells = _cells(samples)
    measured = object_evidence(CABINET, cells)
    above_band = samples[:, 2] > CABINET.bottom + SUPPORT_BAND  # the underside and the lowest 5 cm do not count
    assert abs(measured.points - int(above_band.sum())) <= 0.01 * len(samples)
    assert measured.surface == pytest.approx(1.0)
    assert measured.interior == 0.0
    assert measured.evidence > 0.99


def test_a_box_in_empty_space_has_none():
    cells = _cells(_box_surface(CABINET))
    invented = Box((6.0, 3.0, 0.5), (1.0, 0.5, 1.0), 0.0)
    measured = object_evidence(invented, cells)
    assert (measured.points, measured.evidence) == (0, 0.0)
    assert object_evidence(CABINET, _cells(np.zeros((0, 3)))).evidence == 0.0


def test_the_floor_under_a_box_is_no_evidence_for_it():
    rng = np.random.default_rng(3)
    floor = np.c_[rng.uniform(0, 6, 60000), rng.uniform(0, 6, 60000), np.zeros(60000)]
    chair = Box((3.0, 3.0, 0.45), (0.5, 0.5, 0.9), 0.2)
    rug = Box((3.0, 3.0, 0.005), (2.0, 1.5, 0.01), 0.2)
    assert object_evidence(chair, _cells(floor)).evidence == 0.0
    assert object_evidence(rug, _cells(floor)).evidence > 0.9  # a thin box keeps its lowest cells


def test_seen_from_one_side_is_partial_and_half_off_is_lower():
    front_only = object_evidence(CABINET, _cells(_box_surface(CABINET, faces=[2])))
    # one face of the three best observed, plus the edge rows its points give the faces beside it
    assert 1 / 3 <= front_only.surface <= 0.5
    three_sides = object_evidence(CABINET, _cells(_box_surface(CABINET, faces=[2, 4, 0])))
    assert three_sides.evidence > 0.95 > front_only.evidence > 0.4
    shifted = Box((2.0 + 0.6 * np.cos(0.4), 3.0 + 0.6 * np.sin(0.4), 0.5), CABINET.size, CABINET.yaw)
    assert object_evidence(shifted, _cells(_box_surface(CABINET))).evidence < 0.9


def test_a_box_cut_by_a_wall_has_interior_points():
    rng = np.random.default_rng(1)
    wall = np.c_[rng.uniform(0, 4, 20000), np.full(20000, 1.0), rng.uniform(0, 2.5, 20000)]  # the plane y = 1
    across = Box((2.0, 1.0, 0.5), (1.0, 1.0, 1.0), 0.0)
    measured = object_evidence(across, _cells(wall))
    assert measured.interior > 0.25  # the plane crosses the core
    assert measured.evidence < object_evidence(across, _cells(_box_surface(across))).evidence


def test_score_formula_is_monotone_and_bounded():
    assert evidence_score(0, 1.0, 1.0, 0.0) == 0.0
    assert evidence_score(5, 1.0, 1.0, 0.0) < evidence_score(50, 1.0, 1.0, 0.0) <= 1.0
    assert evidence_score(50, 0.2, 1.0, 0.0) < evidence_score(50, 0.8, 1.0, 0.0)
    assert evidence_score(50, 1.0, 0.2, 0.0) < evidence_score(50, 1.0, 0.8, 0.0)
    assert evidence_score(50, 1.0, 1.0, 1.0) < evidence_score(50, 1.0, 1.0, 0.0)


def test_near_slices_the_axis_aligned_bounds():
    rng = np.random.default_rng(2)
    cells = _cells(rng.uniform(0, 10, (5000, 3)))
    box = Box((5.0, 5.0, 5.0), (1.0, 2.0, 1.0), 0.3)
    xyz, counts = cells.near(box, 0.0)
    corners = box.corners_xy()
    assert len(xyz) == len(counts) > 0
    assert np.all(xyz[:, :2] >= corners.min(axis=0)) and np.all(xyz[:, :2] <= corners.max(axis=0))
    assert np.all(np.abs(xyz[:, 2] - 5.0) <= 0.5)


def _reference_measures(box: Box, cells: ScanCells) -> tuple[int, float, float, float]:
    """The measures as the module's docstring states them, face by face with ``np.unique``: what the
    shared per-axis patch indices must reproduce exactly."""
    margin = cells.cell_size
    xyz, counts = cells.near(box, margin)
    half = np.asarray(box.size, np.float64) / 2
    local = np.c_[box.to_local_xy(xyz[:, :2]), xyz[:, 2] - box.center[2]]
    inside = np.all(np.abs(local) <= half + margin, axis=1)
    tall = box.size[2] > SUPPORT_MIN_HEIGHT
    if tall:
        inside &= local[:, 2] > SUPPORT_BAND - half[2]
    local, counts = local[inside], counts[inside]
    points = int(counts.sum())
    if points == 0:
        return 0, 0.0, 0.0, 0.0
    shell = np.minimum(np.maximum(SHELL_SHARE * 2 * half, 2 * cells.cell_size), half)
    depth = half - np.abs(local)
    shares = []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        n = [int(min(max(round(2 * half[k] / PATCH_SIZE), 1), MAX_PATCHES)) for k in others]
        for positive in (True, False):
            if axis == 2 and tall and not positive:
                continue
            on_face = (depth[:, axis] <= shell[axis]) & ((local[:, axis] >= 0) == positive)
            patch = [np.clip(((local[on_face, k] + half[k]) / (2 * half[k]) * m).astype(np.int64), 0, m - 1)
                     for k, m in zip(others, n, strict=True)]
            shares.append(len(np.unique(patch[0] * n[1] + patch[1])) / (n[0] * n[1]))
    slices = int(min(max(round(2 * half[2] / PATCH_SIZE), 1), MAX_PATCHES))
    level = np.clip(((local[:, 2] + half[2]) / (2 * half[2]) * slices).astype(np.int64), 0, slices - 1)
    bottom_slice = int(np.clip(SUPPORT_BAND / (2 * half[2]) * slices, 0, slices - 1)) if tall else 0
    surface = float(np.mean(sorted(shares, reverse=True)[:OBSERVED_FACES]))
    height = min(len(np.unique(level)) / (slices - bottom_slice), 1.0)
    return points, surface, height, float(counts[np.all(depth > shell, axis=1)].sum() / points)


def test_every_measure_matches_the_face_by_face_reference_on_a_generated_room(room):
    cells = _cells(room.point_cloud.xyz)
    rng = np.random.default_rng(0)
    boxes = [Box.from_object(o) for o in room.graph.objects]
    # decoded boxes are off: shifted, scaled and turned copies, and boxes half out of the scan
    boxes += [Box(tuple(np.asarray(b.center) + rng.normal(0, 0.3, 3)), tuple(np.asarray(b.size) * rng.uniform(0.5, 1.8, 3)),
                  b.yaw + rng.normal(0, 0.3)) for b in boxes]
    measured = 0
    for box in boxes:
        got = object_evidence(box, cells)
        points, surface, height, interior = _reference_measures(box, cells)
        assert (got.points, got.surface, got.height, got.interior) == (points, surface, height, interior)
        measured += points > 0
    assert measured > len(boxes) // 2  # most boxes touch the scan: the comparison is not of empty measures
