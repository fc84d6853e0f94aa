"""Generator v3 room types, construction variants and the held-out style family."""

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from graphwrit3r.model.synth import SynthConfig, SynthConfigError, generate_scene, scene_seed
from graphwrit3r.model.synth.colors import HELDOUT_PALETTES, PALETTES, palette_family, pick_color
from graphwrit3r.model.synth.parts import Kind
from graphwrit3r.schemas.vocab import object_classes_3dssg, scannet20_classes

TINY = {"points_per_m2": 30, "min_points": 1500, "max_points": 4000, "splats_per_m2": 30, "min_splats": 1500,
        "max_splats": 4000}
# ScanNet's 18 detection classes: its 20 benchmark classes less wall, floor and otherfurniture, plus the bin
SCANNET18 = (set(scannet20_classes()) - {"wall", "floor", "otherfurniture"}) | {"trash can"}


@cache
def rooms(room_type: str, family: str = "train", count: int = 6) -> tuple:
    cfg = SynthConfig.preset("v3", room_types=[room_type], style_family=family, **TINY)
    return tuple(generate_scene(scene_seed("val", i), cfg) for i in range(count))


def test_every_scannet18_class_appears_under_its_3dssg_label():
    assert set(object_classes_3dssg()) >= SCANNET18 and len(SCANNET18) == 18
    seen = {o.label for t in ("kitchen", "bathroom", "bedroom", "living room", "office", "dining room")
            for s in rooms(t) for o in s.graph.objects}
    assert seen >= SCANNET18, SCANNET18 - seen
    assert seen <= set(object_classes_3dssg())


def test_room_types_furnish_what_they_are_named_for():
    def labels(room_type):
        return [{o.label for o in s.graph.objects} for s in rooms(room_type)]

    assert all(s.room_type == "kitchen" for s in rooms("kitchen"))
    assert sum("counter" in ls for ls in labels("kitchen")) >= 4
    assert sum("toilet" in ls for ls in labels("bathroom")) >= 4
    assert sum(bool({"shoe rack", "bench", "cabinet", "wardrobe"} & ls) for ls in labels("hallway")) >= 4


def test_room_sizes_follow_the_room_type():
    for s in rooms("hallway"):
        floor = s.graph.objects[0]
        assert min(floor.size[:2]) <= 2.0 + 1e-6 and max(floor.size[:2]) >= 3.0 - 1e-6
        assert sum(o.label == "door" for o in s.graph.objects) >= 1
    for s in rooms("bathroom"):
        assert max(s.graph.objects[0].size[:2]) <= 3.4 + 1e-6


def test_fixtures_stand_where_they_belong():
    for s in rooms("kitchen") + rooms("bathroom"):
        for o in s.objects:
            if o.label == "sink":
                assert o.kind == Kind.WALL_ITEM or s.objects[o.parent].label in ("counter", "bath cabinet")
            if o.label == "shower curtain":
                tub = s.objects[o.parent]
                assert tub.label == "bathtub"
                assert any(abs(o.box.bottom - p.top) < 1e-6 for p in tub.parts)  # on the rim
            if o.label == "kitchen cabinet":
                assert o.kind == Kind.WALL_ITEM and o.box.bottom > 1.2


def test_no_samples_inside_solids_in_the_new_rooms():
    cfg = SynthConfig.preset("v3", depth_noise_m=0.0, blur_fraction=0.0, floater_fraction=0.0, **TINY)
    for room_type in ("kitchen", "bathroom", "hallway"):
        s = generate_scene(scene_seed("test", 1), replace(cfg, room_types=(room_type,)))
        xyz = s.point_cloud.xyz.astype(np.float64)
        for part in (p for o in s.objects + s.clutter for p in o.parts):
            c, sn = np.cos(part.yaw), np.sin(part.yaw)
            d = xyz - np.asarray(part.center)
            local = np.stack([c * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
            assert not (np.abs(local) < np.asarray(part.size) / 2 - 1e-3).all(axis=1).any(), (room_type, s.name)


def _chair_part_counts(scenes) -> set[int]:
    return {len(o.parts) for s in scenes for o in s.objects if o.label == "chair"}


def test_variants_are_drawn_and_the_heldout_family_builds_only_its_own():
    train = rooms("dining room", "train", 8)
    heldout = rooms("dining room", "heldout", 8)
    counts_train, counts_heldout = _chair_part_counts(train), _chair_part_counts(heldout)
    # v2 chair: 6 parts; with arms: 10; office chair: 9; held-out sled chair: 8
    assert {6} < counts_train <= {6, 9, 10}
    assert counts_heldout == {8}


def test_heldout_palettes_are_disjoint_and_used_only_inside_the_family():
    for material, colours in HELDOUT_PALETTES.items():
        assert not set(colours) & set(PALETTES[material]), material
    rng = np.random.default_rng(0)
    assert pick_color(rng, "wood", jitter=0.0) in PALETTES["wood"]
    with palette_family("heldout"):
        assert pick_color(rng, "wood", jitter=0.0) in HELDOUT_PALETTES["wood"]
    assert pick_color(rng, "wood", jitter=0.0) in PALETTES["wood"]
    wall = rooms("hallway", "heldout", 2)[0].objects[2]
    base = np.array(HELDOUT_PALETTES["wall"])
    assert np.abs(base - np.asarray(wall.part_specs[0].color)).max(axis=1).min() < 0.2


@pytest.mark.parametrize("bad", [{"room_types": []}, {"room_types": ["garage"]}, {"style_family": "test"},
                                 {"variant_probability": 2.0}])
def test_invalid_room_and_style_settings_raise_a_typed_error(bad):
    with pytest.raises(SynthConfigError):
        SynthConfig(**bad)
