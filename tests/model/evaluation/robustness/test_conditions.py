"""Each perturbation does what it says to a generated room, and a missing generator feature is skipped, not faked."""

import numpy as np
import pytest

from graphwrit3r.model.evaluation.robustness.conditions import (
    CONDITIONS,
    LOW_FLOOR_Z,
    Y_DOWN_FILE,
    Y_UP_FILE,
    ConditionUnavailable,
    condition_named,
    drop_half,
    floor_at_camera_height,
    regenerated,
    y_down_file,
    y_up_file,
)
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed

CONFIG = SynthConfig(min_points=4_000, max_points=6_000, min_splats=4_000, max_splats=6_000)
SEED = scene_seed("test", 0)


@pytest.fixture(scope="module")
def room():
    return generate_scene(SEED, CONFIG)


def test_drop_half_keeps_half_of_each_modality_with_their_ids(room):
    half = drop_half(room, SEED, CONFIG)
    assert len(half.point_cloud) == len(room.point_cloud) // 2
    assert len(half.gaussians) == len(room.gaussians) // 2
    assert len(half.point_object_ids) == len(half.point_cloud) and len(half.splat_object_ids) == len(half.gaussians)
    assert half.graph == room.graph


def test_floor_at_camera_height_moves_scan_and_graph_together(room):
    low = floor_at_camera_height(room, SEED, CONFIG)
    floor = next(o for o in low.graph.objects if o.label == "floor")
    assert floor.center[2] + floor.size[2] / 2 == pytest.approx(LOW_FLOOR_Z)
    shift = low.point_cloud.xyz - room.point_cloud.xyz
    assert np.allclose(shift[:, :2], 0) and np.allclose(shift[:, 2], shift[0, 2], atol=1e-5)
    moved = low.graph.objects[3].center[2] - room.graph.objects[3].center[2]
    assert moved == pytest.approx(float(shift[0, 2]), abs=1e-5)


@pytest.mark.parametrize(("perturb", "file_up"), [(y_up_file, (0, 1, 0)), (y_down_file, (0, -1, 0))])
def test_axis_files_point_up_along_y_and_keep_the_canonical_graph(room, perturb, file_up):
    turned = perturb(room, SEED, CONFIG)
    assert turned.graph == room.graph  # a writer that finds gravity must give this graph back
    # the floor's points (the lowest in the room) are the lowest along the file's up axis
    floor_rows = room.point_object_ids == next(o.id for o in room.graph.objects if o.label == "floor")
    height = turned.point_cloud.xyz.astype(np.float64) @ np.asarray(file_up, np.float64)
    assert np.allclose(height, room.point_cloud.xyz[:, 2], atol=1e-5)
    assert height[floor_rows].mean() < np.percentile(height, 20)


def test_axis_matrices_are_proper_rotations():
    for m in (Y_UP_FILE, Y_DOWN_FILE):
        assert np.allclose(m @ m.T, np.eye(3)) and np.isclose(np.linalg.det(m), 1.0)


def test_scan_artifact_conditions_change_the_scan_but_not_the_graph(room):
    strays = condition_named("strays").perturb(room, SEED, CONFIG)
    assert len(strays.point_cloud) > len(room.point_cloud)
    assert strays.graph.objects == room.graph.objects
    wall = condition_named("unscanned_wall").perturb(room, SEED, CONFIG)
    assert len(wall.point_cloud) < len(room.point_cloud)


def test_regenerated_skips_a_field_the_generator_lacks_and_reports_a_bad_value(room):
    with pytest.raises(ConditionUnavailable, match="no field not_a_field"):
        regenerated(not_a_field=1)(room, SEED, CONFIG)
    with pytest.raises(ConditionUnavailable, match="refused"):
        regenerated(furniture_scale=100.0)(room, SEED, CONFIG)


def test_furniture_scale_regenerates_the_same_room_with_scaled_furniture(room):
    scaled = condition_named("furniture_x1.25").perturb(room, SEED, CONFIG)
    assert [o.label for o in scaled.graph.objects][:3] == [o.label for o in room.graph.objects][:3]


def test_condition_names_are_unique_and_clean_comes_first():
    names = [c.name for c in CONDITIONS]
    assert names[0] == "clean" and len(set(names)) == len(names)
    with pytest.raises(KeyError):
        condition_named("nope")


def test_scan_artifact_conditions_measure_observed_boxes_again():
    config = SynthConfig.preset("v4", min_points=4_000, max_points=6_000, min_splats=4_000, max_splats=6_000)
    room = generate_scene(SEED, config)
    corridor = condition_named("corridor").perturb(room, SEED, config)
    doors = [(a, b) for a, b in zip(room.graph.objects, corridor.graph.objects, strict=True) if a.label == "door"]
    assert doors and any(a.size != b.size for a, b in doors)  # the opened leaf is part of the door's box
    strays = condition_named("strays").perturb(room, SEED, config)
    assert strays.graph.objects == room.graph.objects  # unlabelled strays change no box


@pytest.mark.parametrize("index", [0, 4, 9])  # rooms of the benchmark with one, three and one doors
def test_corridor_door_box_holds_one_leaf_both_modalities_show(index):
    config = SynthConfig.preset("v4", min_points=4_000, max_points=6_000, min_splats=4_000, max_splats=6_000)
    seed = scene_seed("test", index)
    room = generate_scene(seed, config)
    corridor = condition_named("corridor").perturb(room, seed, config)
    for closed, opened in zip(room.graph.objects, corridor.graph.objects, strict=True):
        if closed.label != "door":
            continue
        # a leaf turned 60-110 degrees into the room spans at most half its width along the wall (plus
        # the jamb's noise); two leaves hinged at opposite jambs spanned up to 1.6 widths
        assert opened.size[0] <= 0.5 * closed.size[0] + 0.1
        assert opened.size[1] >= 0.8 * closed.size[0]  # and reaches about a width into the room
