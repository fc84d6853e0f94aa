"""Generator v3 content: the v2 defaults stay byte-identical, and each v3 knob does what it says."""

import hashlib
import json
import math
from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from graphwrit3r.model.geometry.box import Box, footprint_gap
from graphwrit3r.model.synth import SynthConfig, SynthConfigError, catalog, generate_scene, scene_seed
from graphwrit3r.model.synth.config import GENERATOR_PRESETS
from graphwrit3r.model.synth.layout import _Furnisher, room_aabb
from graphwrit3r.model.synth.parts import Kind
from graphwrit3r.model.synth.room import draw_shape
from graphwrit3r.model.synth.sizes import SIZE_ANCHORS, SPREAD_CAPS, resized, size_factors
from graphwrit3r.model.training.cell_classes import object_classes, voxel_classes

from .conftest import LIGHT_CONFIG

V3_LIGHT = SynthConfig.preset("v3", points_per_m2=100, min_points=4000, max_points=12000, splats_per_m2=100,
                              min_splats=4000, max_splats=12000)


# graph fields the schema gained after these hashes were taken (all empty on generated scenes)
LATER_FIELDS = {"objects": {"__all__": {"evidence", "evidence_detail"}}, "relationships": {"__all__": {"consistency"}},
                "warnings": True}


def _scene_hash(s) -> str:
    h = hashlib.sha256(s.graph.model_dump_json(exclude=LATER_FIELDS).encode())
    for a in (s.point_cloud.xyz, s.point_cloud.rgb, s.point_cloud.normals, s.point_object_ids, s.gaussians.xyz,
              s.gaussians.rgb, s.gaussians.opacity, s.gaussians.scale, s.gaussians.quat, s.splat_object_ids):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


# sha256 (first 16 hex digits) of graph JSON + every array, made by the generator before v3 existed.
# The arrays go through numpy's float kernels: a CPU whose SIMD paths round differently may need these
# re-measured with the v2 code (git show <v2 commit>:model/synth) rather than edited to pass.
V2_HASHES = {("train", 0): "7858fef298b721e5", ("train", 1): "6b9efe9836278317", ("val", 2): "57e7ec949556eb0b",
             ("test", 3): "1dc4dd2718882357"}


@pytest.mark.parametrize("split,index", sorted(V2_HASHES))
def test_default_config_reproduces_the_v2_scenes(split, index):
    s = generate_scene(scene_seed(split, index), LIGHT_CONFIG)
    assert s.graph.model.version == "2" and not s.clutter
    assert _scene_hash(s) == V2_HASHES[(split, index)]


@cache
def v3_scenes():
    return tuple(generate_scene(scene_seed("val", i), V3_LIGHT) for i in range(8))


def test_v3_preset_is_plain_json_and_recorded_as_version_3():
    overrides = json.loads(json.dumps(GENERATOR_PRESETS["v3"]))  # as a training config's "synth" block holds it
    assert SynthConfig(**overrides) == SynthConfig.preset("v3")
    assert SynthConfig().generator_version == "2" and SynthConfig(furniture_scale=0.8).generator_version == "3"
    assert all(s.graph.model.version == "3" for s in v3_scenes())
    with pytest.raises(SynthConfigError):
        SynthConfig.preset("v9")


@pytest.mark.parametrize("bad", [{"size_spread": -0.1}, {"size_spread": 2.0}, {"furniture_scale": 0.0},
                                 {"off_axis_probability": 1.5}, {"clutter_count_range": (5, 2)},
                                 {"free_standing_range": (0, 10**6)}, {"shelf_variety": -1}])
def test_invalid_v3_settings_raise_a_typed_error(bad):
    with pytest.raises(SynthConfigError):
        SynthConfig(**bad)


def test_sizes_spread_around_the_anchor_within_the_class_caps():
    rng = np.random.default_rng(0)
    spread = 0.35
    sizes = []
    for _ in range(300):
        t = catalog.chair(rng)
        sizes.append(resized(t, size_factors(rng, t, spread, 1.0)).size)
    sizes = np.array(sizes)
    anchor = np.array(SIZE_ANCHORS["chair"])
    ratio = sizes / anchor
    assert ratio[:, :2].min() < 1 / 1.3 and ratio[:, :2].max() > 1.3  # width and depth: the full +-35 %
    cap = SPREAD_CAPS["chair"][2]
    assert ratio[:, 2].min() >= 1 / (1 + cap) - 1e-9 and ratio[:, 2].max() <= 1 + cap + 1e-9  # seat height kept
    assert abs(np.exp(np.log(ratio).mean(axis=0)) - 1).max() < 0.06  # centred on the anchor


def test_resized_templates_keep_their_frame_and_surfaces():
    t = catalog.desk(np.random.default_rng(1))
    r = resized(t, (1.2, 0.8, 1.1))
    assert np.allclose(r.size, np.array(t.size) * (1.2, 0.8, 1.1))
    lo = np.min([np.array(p.center) - np.array(p.size) / 2 for p in r.parts], axis=0)
    hi = np.max([np.array(p.center) + np.array(p.size) / 2 for p in r.parts], axis=0)
    assert np.allclose((lo[:2] + hi[:2]) / 2, 0, atol=1e-9) and abs(lo[2]) < 1e-9  # bottom centre at the origin
    assert math.isclose(r.surfaces[0].z, r.size[2])  # the top is still the desk's top


@pytest.mark.parametrize("scale", [0.8, 1.25])
def test_furniture_scale_multiplies_furniture_and_leaves_the_room(scale):
    cfg = SynthConfig(furniture_scale=scale, points_per_m2=20, min_points=1000, max_points=2000, splats_per_m2=20,
                      min_splats=1000, max_splats=2000)
    chairs, beds = [], []
    for i in range(12):
        s = generate_scene(scene_seed("val", i), cfg)
        base = generate_scene(scene_seed("val", i), replace(cfg, furniture_scale=1.0))
        # the room is drawn before the furniture (its world offset after it, so only its shape is kept)
        assert s.graph.objects[0].size == base.graph.objects[0].size
        chairs += [o.size for o in s.graph.objects if o.label == "chair"]
        beds += [o.size for o in s.graph.objects if o.label == "bed"]
    assert chairs and beds
    # v2 recipes: chair width 0.42-0.5 m, bed length 1.9-2.15 m (catalog.chair, catalog.bed)
    assert all(0.42 * scale - 1e-3 <= c[0] <= 0.5 * scale + 1e-3 for c in chairs)
    assert all(1.9 * scale - 1e-3 <= b[1] <= 2.15 * scale + 1e-3 for b in beds)


def _is_off_axis(yaw: float, wall_yaw: float) -> bool:
    q = ((yaw - wall_yaw) / (math.pi / 2)) % 1.0
    return 1e-4 < q < 1 - 1e-4


def test_some_free_standing_furniture_is_turned_off_the_room_axes_without_collisions():
    turned = 0
    cfg = replace(V3_LIGHT, off_axis_probability=1.0, room_types=("living room", "dining room", "office"))
    for s in v3_scenes()[:4] + tuple(generate_scene(scene_seed("val", i), cfg) for i in range(6)):
        wall_yaw = next(o.box.yaw for o in s.objects if o.kind == Kind.WALL)
        furniture = [o for o in s.objects if o.kind == Kind.FURNITURE]
        turned += sum(_is_off_axis(o.box.yaw, wall_yaw) for o in furniture)
        for i, a in enumerate(furniture):
            for b in furniture[i + 1:]:
                assert footprint_gap(a.box, b.box) > 0, (s.name, a.label, b.label)
    assert turned >= 6


def test_turned_aabb_covers_the_turned_footprint():
    t = catalog.table(np.random.default_rng(3))
    for yaw in (0.3, 1.0, -2.2, math.pi / 2):
        aabb = room_aabb(t, np.array([2.0, 3.0, 0.0]), yaw)
        corners = Box((2.0, 3.0, t.size[2] / 2), t.size, yaw).corners_xy()
        assert np.allclose(corners.min(axis=0), aabb[:2]) and np.allclose(corners.max(axis=0), aabb[3:5])


def test_boxes_enclose_the_points_of_turned_and_resized_objects():
    for s in v3_scenes():
        xyz = s.point_cloud.xyz.astype(np.float64)
        for o in s.graph.objects:
            mine = xyz[s.point_object_ids == o.id]
            if len(mine) >= 20:
                box = Box(o.center, o.size, o.yaw)
                c, sn = math.cos(box.yaw), math.sin(box.yaw)
                d = mine - np.asarray(box.center)
                local = np.stack([c * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
                assert (np.abs(local) <= np.asarray(box.size) / 2 + 0.02).all(axis=1).mean() > 0.98, (s.name, o.label)


def test_clutter_is_scanned_but_never_labelled():
    with_clutter = 0
    for s in v3_scenes():
        assert all(o.label != "clutter" for o in s.graph.objects)
        if not s.clutter:
            continue
        with_clutter += 1
        unlabelled = s.point_object_ids == -1
        assert unlabelled.any()
        # every unlabelled point lies on a clutter part
        pts = s.point_cloud.xyz[unlabelled].astype(np.float64)
        near = np.zeros(len(pts), bool)
        for part in (p for c in s.clutter for p in c.parts):
            c, sn = math.cos(part.yaw), math.sin(part.yaw)
            d = pts - np.asarray(part.center)
            local = np.stack([c * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
            near |= (np.abs(local) <= np.asarray(part.size) / 2 + 0.03).all(axis=1)
        assert near.all()
        # the per-cell class targets skip them
        classes = object_classes(s.graph, ["floor", "wall", "chair", "bed"])
        rows, cls = voxel_classes(np.arange(len(s.point_object_ids)), s.point_object_ids, classes)
        assert not np.isin(rows, np.nonzero(unlabelled)[0]).any()
    assert with_clutter >= 6


def test_clutter_does_not_collide_with_furniture():
    for s in v3_scenes():
        furniture = [o for o in s.objects if o.kind == Kind.FURNITURE]
        for c in s.clutter:
            if c.kind != Kind.FURNITURE:  # on a surface: checked by the surface placement
                continue
            assert all(footprint_gap(c.box, f.box) > 0 for f in furniture), s.name


def test_shelf_variety_gives_mixed_or_empty_boards():
    rng = np.random.default_rng(5)
    cfg = SynthConfig(shelf_variety=1.0)
    f = _Furnisher(rng, cfg, draw_shape(rng, cfg, 0.0))
    boards = [s for _ in range(40) for s in f.furniture("bookshelf").surfaces]
    assert boards and all(s.accepts == catalog.ON_SHELF_MIXED for s in boards)
    assert len(boards) < 40 * 3  # some boards were left empty (a shelf has 3-5)
    v2 = _Furnisher(rng, SynthConfig(), draw_shape(rng, SynthConfig(), 0.0)).furniture("bookshelf")
    assert all(s.accepts == catalog.IN_SHELF for s in v2.surfaces)
