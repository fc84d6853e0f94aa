"""Fitting decoded boxes to the scan: wrong sizes come back to the tight box, walls stay out, thin evidence changes nothing."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import box_iou
from graphwrit3r.model.grounding.box_fit import MIN_SAMPLES, RoomShell, fit_box, is_fitted_label
from graphwrit3r.model.grounding.evidence import ScanCells
from graphwrit3r.model.grounding.scene import SceneGrounding
from graphwrit3r.model.synth import generate_scene, scene_seed
from graphwrit3r.schemas.graph import SceneObject

from .conftest import LIGHT


def _scaled(obj: SceneObject, factor: float) -> SceneObject:
    """``obj`` with its box scaled about its centre, its bottom kept (a decoder's wrong size template)."""
    size = tuple(s * factor for s in obj.size)
    bottom = obj.center[2] - obj.size[2] / 2
    return obj.model_copy(update={"size": size, "center": (obj.center[0], obj.center[1], bottom + size[2] / 2)})


def test_scaled_boxes_of_a_generated_room_fit_back_to_their_tight_boxes():
    room = generate_scene(scene_seed("test", 3), replace(LIGHT, box_convention="observed", points_per_m2=400, max_points=60000))
    shell = [o for o in room.graph.objects if not is_fitted_label(o.label)]
    furniture = [o for o in room.graph.objects if is_fitted_label(o.label)]
    for factor in (0.8, 1.25):
        grounding = SceneGrounding.from_samples(room.point_cloud.xyz, fit_boxes=True)
        decoded = [_scaled(o, factor) for o in furniture]
        fitted, _ = grounding.ground(shell + decoded, [])
        # the well-scanned objects: enough samples in their true box that the scan can measure them
        pairs = [
            (d, f, t) for d, f, t in zip(decoded, fitted[len(shell):], furniture, strict=True)
            if grounding.measure(t).points >= 4 * MIN_SAMPLES
        ]
        assert len(pairs) >= 4
        assert all(f.evidence_detail["box_fit"] == 1.0 for _, f, _ in pairs)
        before = [box_iou(Box.from_object(d), Box.from_object(t)) for d, _, t in pairs]
        after = [box_iou(Box.from_object(f), Box.from_object(t)) for _, f, t in pairs]
        assert np.median(after) > 0.75 and np.median(after) > np.median(before) + 0.2, (factor, before, after)
        ratio = [(Box.from_object(f).volume / Box.from_object(t).volume) ** (1 / 3) for _, f, t in pairs]
        assert 0.9 < np.median(ratio) < 1.1, (factor, ratio)


def _cabinet_by_a_wall(rng: np.random.Generator) -> tuple[np.ndarray, Box, Box]:
    """Samples of a wall at x = 0 (0.1 m thick, behind it) and a 0.6 m cabinet standing against it; the two boxes."""
    wall = np.c_[rng.uniform(-0.1, 0.0, 6000), rng.uniform(-2, 2, 6000), rng.uniform(0, 2.5, 6000)]
    faces = rng.uniform(0, 1, (4000, 3)) * [0.6, 0.8, 0.9] + [0.0, -0.4, 0.0]
    faces[:2000, 0] = 0.6  # the front, seen
    faces[2000:, 2] = 0.9  # the top
    floor = np.c_[rng.uniform(-0.1, 2, 8000), rng.uniform(-2, 2, 8000), rng.normal(0, 0.01, 8000)]
    return np.concatenate([wall, faces, floor]), Box((-0.05, 0.0, 1.25), (0.1, 4.0, 2.5)), Box((0.3, 0.0, 0.45), (0.6, 0.8, 0.9))


def _cells(xyz: np.ndarray, cell: float = 0.025) -> ScanCells:
    unique, counts = np.unique(np.floor(xyz / cell).astype(np.int64), axis=0, return_counts=True)
    return ScanCells((unique + 0.5) * cell, counts, cell)


def test_a_box_next_to_a_wall_does_not_grow_into_it():
    xyz, wall, cabinet = _cabinet_by_a_wall(np.random.default_rng(0))
    cells = _cells(xyz)
    decoded = Box((0.35, 0.0, 0.4), (0.5, 0.7, 0.8))  # too small, and off the wall
    fitted = fit_box(decoded, cells, RoomShell(floor_z=0.0, boxes=(wall,)))
    assert fitted is not None
    lo = fitted.center[0] - fitted.size[0] / 2
    assert -0.03 <= lo <= 0.06, lo  # up to the wall's face, not into it
    assert abs(fitted.size[0] - 0.6) < 0.08 and abs(fitted.size[1] - 0.8) < 0.06
    assert abs(fitted.bottom) < 0.02 and abs(fitted.top - 0.9) < 0.04  # stands on the floor, top measured
    assert box_iou(fitted, cabinet) > 0.8 > box_iou(decoded, cabinet)


def test_without_the_decoded_wall_the_same_box_would_take_the_wall_in():
    xyz, _, _ = _cabinet_by_a_wall(np.random.default_rng(0))
    decoded = Box((0.35, 0.0, 0.4), (0.5, 0.7, 0.8))
    fitted = fit_box(decoded, _cells(xyz), RoomShell(floor_z=0.0))
    assert fitted is not None and fitted.center[0] - fitted.size[0] / 2 < -0.02  # what the shell rule prevents


def test_too_few_samples_leave_the_box_unchanged():
    rng = np.random.default_rng(1)
    sparse = rng.uniform(0, 0.6, (MIN_SAMPLES // 2, 3)) + [0, 0, 0.2]
    assert fit_box(Box((0.3, 0.3, 0.5), (0.5, 0.5, 0.6)), _cells(sparse), RoomShell(floor_z=0.0)) is None
    grounding = SceneGrounding.from_samples(sparse, fit_boxes=True)
    chair = SceneObject(id=1, label="chair", center=(0.3, 0.3, 0.5), size=(0.5, 0.5, 0.6), yaw=0.0)
    kept = grounding.object(chair)
    assert (kept.center, kept.size, kept.evidence_detail["box_fit"]) == (chair.center, chair.size, 0.0)


def test_walls_and_floors_are_not_fitted():
    xyz, _, _ = _cabinet_by_a_wall(np.random.default_rng(2))
    grounding = SceneGrounding.from_samples(xyz, fit_boxes=True)
    wall = SceneObject(id=1, label="Wall", center=(-0.05, 0.0, 1.0), size=(0.2, 3.0, 2.0), yaw=0.0)
    kept = grounding.object(wall)
    assert (kept.center, kept.size) == (wall.center, wall.size) and "box_fit" not in kept.evidence_detail


def _box_faces(rng: np.random.Generator, lo: tuple[float, float, float], hi: tuple[float, float, float], n: int) -> np.ndarray:
    """Samples on the top and the four sides of the axis-aligned box ``lo``..``hi`` (what a scan sees of it)."""
    lo_, hi_ = np.asarray(lo), np.asarray(hi)
    xyz = rng.uniform(lo_, hi_, (n, 3))
    face = rng.integers(0, 5, n)
    for k, (axis, end) in enumerate(((0, lo_), (0, hi_), (1, lo_), (1, hi_), (2, hi_))):
        xyz[face == k, axis] = end[axis]
    return xyz


def _floor(rng: np.random.Generator) -> np.ndarray:
    return np.c_[rng.uniform(-1.5, 3.0, 12000), rng.uniform(-1.5, 1.5, 12000), rng.normal(0, 0.005, 12000)]


def test_a_box_decoded_far_too_small_grows_to_the_whole_object():
    rng = np.random.default_rng(3)
    cabinet = Box((0.75, 0.0, 0.45), (1.5, 0.6, 0.9))  # the real one
    xyz = np.concatenate([_box_faces(rng, (0.0, -0.3, 0.0), (1.5, 0.3, 0.9), 8000), _floor(rng)])
    decoded = Box((0.5, 0.0, 0.475), (0.9, 0.4, 0.95))  # a footprint x0.6, off to one side: the real faces lie past the search box
    fitted = fit_box(decoded, _cells(xyz), RoomShell(floor_z=0.0))
    assert fitted is not None
    assert np.allclose(fitted.size, cabinet.size, atol=0.05), fitted.size
    assert np.allclose(fitted.center, cabinet.center, atol=0.03), fitted.center
    assert box_iou(fitted, cabinet) > 0.85 > 0.5 > box_iou(decoded, cabinet)


def test_clutter_that_does_not_touch_the_object_is_left_out():
    rng = np.random.default_rng(4)
    desk = Box((0.6, 0.0, 0.375), (1.2, 0.6, 0.75))
    bin_ = _box_faces(rng, (1.35, -0.15, 0.0), (1.6, 0.15, 0.4), 1500)  # an undecoded bin 15 cm beside it
    xyz = np.concatenate([_box_faces(rng, (0.0, -0.3, 0.0), (1.2, 0.3, 0.75), 6000), bin_, _floor(rng)])
    fitted = fit_box(desk, _cells(xyz), RoomShell(floor_z=0.0))
    assert fitted is not None
    assert abs(fitted.center[0] + fitted.size[0] / 2 - 1.2) < 0.03  # its own face, not the bin's
    assert box_iou(fitted, desk) > 0.9


def test_a_scaled_object_comes_back_at_its_scale():
    rng = np.random.default_rng(5)
    template = Box((0.0, 0.0, 0.4), (1.0, 0.6, 0.8))  # what a decoder writes whatever the object's size
    for factor in (0.8, 1.25, 1.6):
        size = np.asarray(template.size) * (factor, factor, 1.0)  # its footprint scaled: its top is in the template
        lo, hi = (-size[0] / 2, -size[1] / 2, 0.0), (size[0] / 2, size[1] / 2, size[2])
        xyz = np.concatenate([_box_faces(rng, lo, hi, 8000), _floor(rng)])
        fitted = fit_box(template, _cells(xyz), RoomShell(floor_z=0.0))
        assert fitted is not None
        assert np.allclose(fitted.size, size, rtol=0.05, atol=0.02), (factor, fitted.size)
