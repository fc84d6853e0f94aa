"""Builders of furniture, small objects and wall items from box parts.

Each builder draws its dimensions from ranges typical of real furniture, builds the parts in
the object's frame (x along the object, +y its front, z up; see :mod:`parts`) and names the
surfaces on which small objects may go. Labels are 3DSSG classes, one label per geometry
(no synonyms such as couch/sofa), so a label is predictable from the shape.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .colors import pick_color
from .parts import FACE_PY, Part, Surface, Symmetry, Template, box_part, normalised

Rng = np.random.Generator
Builder = Callable[[Rng], Template]


def _u(rng: Rng, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _legs(x: float, y: float, leg: float, z1: float, color) -> list[Part]:
    """Four square legs with outer corners at (+-x, +-y)."""
    return [box_part(sx * x - (leg if sx > 0 else 0), sx * x + (0 if sx > 0 else leg),
                     sy * y - (leg if sy > 0 else 0), sy * y + (0 if sy > 0 else leg), 0.0, z1, color)
            for sx in (-1, 1) for sy in (-1, 1)]


# ---------------------------------------------------------------- small objects (on surfaces)

ON_TABLE = ("book_lying", "cup", "bottle", "vase", "plant_small", "plate", "box")
ON_DESK = ("monitor", "laptop", "book_lying", "cup", "table_lamp", "bottle", "box", "plant_small")
ON_NIGHTSTAND = ("table_lamp", "book_lying", "cup", "bottle", "plant_small")
ON_CABINET = ("vase", "plant_small", "box", "book_lying", "bottle", "table_lamp")
IN_SHELF = ("book_standing", "book_standing", "book_standing", "box", "vase", "plant_small")
ON_SHELF_MIXED = ("box", "vase", "plant_small", "bottle", "book_lying", "cup", "book_standing")  # v3 shelf boards


def book_lying(rng: Rng) -> Template:
    c = pick_color(rng, "paper")
    w, d, h = _u(rng, 0.17, 0.25), _u(rng, 0.22, 0.3), _u(rng, 0.02, 0.045)
    return normalised("book", [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h, c)], Symmetry.HALF)


def book_standing(rng: Rng) -> Template:
    c = pick_color(rng, "paper")
    w, d, h = _u(rng, 0.02, 0.05), _u(rng, 0.15, 0.24), _u(rng, 0.18, 0.28)
    return normalised("book", [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h, c)], Symmetry.HALF)


def cup(rng: Rng) -> Template:
    w, h = _u(rng, 0.07, 0.09), _u(rng, 0.08, 0.11)
    return normalised("cup", [box_part(-w / 2, w / 2, -w / 2, w / 2, 0, h, pick_color(rng, "ceramic"))],
                      Symmetry.QUARTER)


def bottle(rng: Rng) -> Template:
    c = pick_color(rng, "glass")
    w, h, n, nh = _u(rng, 0.06, 0.09), _u(rng, 0.15, 0.24), 0.025, _u(rng, 0.05, 0.08)
    return normalised("bottle", [box_part(-w / 2, w / 2, -w / 2, w / 2, 0, h, c),
                                 box_part(-n / 2, n / 2, -n / 2, n / 2, h, h + nh, c)], Symmetry.QUARTER)


def vase(rng: Rng) -> Template:
    c = pick_color(rng, "ceramic")
    w, h = _u(rng, 0.1, 0.16), _u(rng, 0.15, 0.3)
    n = w * 0.6
    return normalised("vase", [box_part(-w / 2, w / 2, -w / 2, w / 2, 0, h * 0.75, c),
                               box_part(-n / 2, n / 2, -n / 2, n / 2, h * 0.75, h, c)], Symmetry.QUARTER)


def table_lamp(rng: Rng) -> Template:
    base, stem = pick_color(rng, "metal"), pick_color(rng, "metal")
    bw, sh, shade_w, shade_h = _u(rng, 0.12, 0.18), _u(rng, 0.2, 0.3), _u(rng, 0.2, 0.3), _u(rng, 0.15, 0.2)
    return normalised("table lamp", [
        box_part(-bw / 2, bw / 2, -bw / 2, bw / 2, 0, 0.03, base),
        box_part(-0.01, 0.01, -0.01, 0.01, 0.03, 0.03 + sh, stem),
        box_part(-shade_w / 2, shade_w / 2, -shade_w / 2, shade_w / 2, 0.03 + sh, 0.03 + sh + shade_h,
                 pick_color(rng, "linen")),
    ], Symmetry.QUARTER)


def plant_small(rng: Rng) -> Template:
    pw, ph, fw, fh = _u(rng, 0.1, 0.16), _u(rng, 0.1, 0.15), _u(rng, 0.15, 0.3), _u(rng, 0.12, 0.3)
    return normalised("plant", [
        box_part(-pw / 2, pw / 2, -pw / 2, pw / 2, 0, ph, pick_color(rng, "ceramic")),
        box_part(-fw / 2, fw / 2, -fw / 2, fw / 2, ph, ph + fh, pick_color(rng, "leaf"), density=0.7),
    ], Symmetry.QUARTER)


def box(rng: Rng) -> Template:
    w, d, h = _u(rng, 0.15, 0.4), _u(rng, 0.15, 0.35), _u(rng, 0.15, 0.3)
    return normalised("box", [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h, pick_color(rng, "paper"))], Symmetry.HALF)


def plate(rng: Rng) -> Template:
    w, h = _u(rng, 0.2, 0.27), _u(rng, 0.015, 0.025)
    return normalised("plate", [box_part(-w / 2, w / 2, -w / 2, w / 2, 0, h, pick_color(rng, "ceramic"))],
                      Symmetry.QUARTER)


def laptop(rng: Rng) -> Template:
    c = pick_color(rng, "metal")
    w, d, sh = _u(rng, 0.3, 0.36), _u(rng, 0.21, 0.25), _u(rng, 0.2, 0.23)
    return normalised("laptop", [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, 0.02, c),
                                 box_part(-w / 2, w / 2, -d / 2, -d / 2 + 0.012, 0.02, 0.02 + sh, c)], Symmetry.NONE)


def _screen(rng: Rng, label: str, width: tuple[float, float], height: tuple[float, float]) -> Template:
    frame = pick_color(rng, "screen")
    sw, st, sh = _u(rng, *width), _u(rng, 0.03, 0.05), _u(rng, *height)
    bw, bd = sw * _u(rng, 0.3, 0.4), _u(rng, 0.14, 0.2)
    neck = _u(rng, 0.06, 0.14)
    return normalised(label, [
        box_part(-bw / 2, bw / 2, -bd / 2, bd / 2, 0, 0.015, frame),
        box_part(-0.025, 0.025, -bd / 2, -bd / 2 + 0.03, 0.015, 0.015 + neck, frame),
        box_part(-sw / 2, sw / 2, -bd / 2 - st, -bd / 2, 0.015 + neck * 0.5, 0.015 + neck * 0.5 + sh, frame),
    ], Symmetry.NONE)


def monitor(rng: Rng) -> Template:
    return _screen(rng, "monitor", (0.45, 0.65), (0.28, 0.38))


def tv(rng: Rng) -> Template:
    return _screen(rng, "tv", (0.8, 1.3), (0.5, 0.75))


def pillow(rng: Rng) -> Template:
    w, d, h = _u(rng, 0.5, 0.7), _u(rng, 0.3, 0.42), _u(rng, 0.1, 0.14)
    return normalised("pillow", [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h, pick_color(rng, "linen"))], Symmetry.HALF)


SMALL_BUILDERS: dict[str, Builder] = {
    "book_lying": book_lying, "book_standing": book_standing, "cup": cup, "bottle": bottle, "vase": vase,
    "table_lamp": table_lamp, "plant_small": plant_small, "box": box, "plate": plate, "laptop": laptop,
    "monitor": monitor, "tv": tv, "pillow": pillow,
}


# ---------------------------------------------------------------- furniture (on the floor)

def bed(rng: Rng) -> Template:
    wood, linen = pick_color(rng, "wood"), pick_color(rng, "linen")
    w, length = _u(rng, 0.9, 1.8), _u(rng, 1.9, 2.15)
    frame_h, matt_h, head_h, head_t = _u(rng, 0.2, 0.35), _u(rng, 0.15, 0.25), _u(rng, 0.85, 1.2), 0.06
    y0 = -length / 2 + head_t
    top = frame_h + matt_h
    return normalised("bed", [
        box_part(-w / 2, w / 2, y0, length / 2, 0, frame_h, wood),
        box_part(-w / 2 + 0.03, w / 2 - 0.03, y0 + 0.02, length / 2 - 0.03, frame_h, top, linen),
        box_part(-w / 2, w / 2, -length / 2, y0, 0, head_h, wood),
    ], Symmetry.NONE, [Surface(-w / 2 + 0.08, w / 2 - 0.08, y0 + 0.05, y0 + 0.6, top, 0.5, ("pillow",))])


def nightstand(rng: Rng) -> Template:
    wood, accent = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, h = _u(rng, 0.4, 0.55), _u(rng, 0.35, 0.45), _u(rng, 0.45, 0.6)
    return normalised("nightstand", [
        box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h - 0.03, wood),
        box_part(-w / 2 - 0.01, w / 2 + 0.01, -d / 2, d / 2 + 0.01, h - 0.03, h, wood),
        box_part(-w / 2 + 0.03, w / 2 - 0.03, d / 2, d / 2 + 0.015, h * 0.45, h - 0.06, accent),
    ], Symmetry.NONE, [Surface(-w / 2 + 0.02, w / 2 - 0.02, -d / 2 + 0.02, d / 2 - 0.02, h, 0.6, ON_NIGHTSTAND)])


def wardrobe(rng: Rng) -> Template:
    wood, door = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, h = _u(rng, 0.8, 1.6), _u(rng, 0.55, 0.65), _u(rng, 1.8, 2.2)
    return normalised("wardrobe", [
        box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h, wood),
        box_part(-w / 2 + 0.02, -0.005, d / 2, d / 2 + 0.02, 0.08, h - 0.03, door),
        box_part(0.005, w / 2 - 0.02, d / 2, d / 2 + 0.02, 0.08, h - 0.03, door),
    ], Symmetry.NONE)


def desk(rng: Rng) -> Template:
    wood, metal = pick_color(rng, "wood"), pick_color(rng, "metal")
    w, d, h, t = _u(rng, 1.0, 1.6), _u(rng, 0.6, 0.8), _u(rng, 0.72, 0.77), 0.03
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2, h - t, h, wood)]
    if rng.random() < 0.5:
        parts += _legs(w / 2 - 0.02, d / 2 - 0.02, 0.045, h - t, metal)
    else:
        parts += [box_part(-w / 2, -w / 2 + 0.025, -d / 2 + 0.02, d / 2 - 0.02, 0, h - t, wood),
                  box_part(w / 2 - 0.025, w / 2, -d / 2 + 0.02, d / 2 - 0.02, 0, h - t, wood)]
    return normalised("desk", parts, Symmetry.NONE,
                      [Surface(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.04, d / 2 - 0.05, h, 0.8, ON_DESK)])


def chair(rng: Rng) -> Template:
    c, legc = pick_color(rng, "wood"), pick_color(rng, "metal" if rng.random() < 0.5 else "wood")
    w, d, seat_h, seat_t = _u(rng, 0.42, 0.5), _u(rng, 0.42, 0.5), _u(rng, 0.42, 0.48), _u(rng, 0.04, 0.06)
    back_t, back_h, leg = _u(rng, 0.03, 0.05), _u(rng, 0.35, 0.5), _u(rng, 0.03, 0.04)
    return normalised("chair", [
        box_part(-w / 2, w / 2, -d / 2, d / 2, seat_h - seat_t, seat_h, c),
        box_part(-w / 2, w / 2, -d / 2, -d / 2 + back_t, seat_h, seat_h + back_h, c),
        *_legs(w / 2 - 0.01, d / 2 - 0.01, leg, seat_h - seat_t, legc),
    ], Symmetry.NONE)


def bookshelf(rng: Rng) -> Template:
    wood = pick_color(rng, "wood")
    w, d, h, t, back_t = _u(rng, 0.6, 1.2), _u(rng, 0.28, 0.38), _u(rng, 1.2, 2.0), 0.02, 0.01
    boards = int(rng.integers(3, 6))
    levels = np.linspace(0.0, h - t, boards + 1)
    parts = [box_part(-w / 2, -w / 2 + t, -d / 2, d / 2, 0, h, wood), box_part(w / 2 - t, w / 2, -d / 2, d / 2, 0, h, wood),
             box_part(-w / 2 + t, w / 2 - t, -d / 2, -d / 2 + back_t, 0, h, wood)]
    surfaces = []
    for i, z in enumerate(levels):
        parts.append(box_part(-w / 2 + t, w / 2 - t, -d / 2 + back_t, d / 2, z, z + t, wood))
        if i < boards:
            surfaces.append(Surface(-w / 2 + t + 0.01, w / 2 - t - 0.01, -d / 2 + back_t + 0.01, d / 2 - 0.01,
                                    z + t, levels[i + 1] - z - t - 0.01, IN_SHELF))
    return normalised("bookshelf", parts, Symmetry.NONE, surfaces)


def cabinet(rng: Rng) -> Template:
    wood, door = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, h = _u(rng, 0.6, 1.2), _u(rng, 0.4, 0.6), _u(rng, 0.7, 1.0)
    return normalised("cabinet", [
        box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h - 0.03, wood),
        box_part(-w / 2 - 0.01, w / 2 + 0.01, -d / 2, d / 2 + 0.02, h - 0.03, h, wood),
        box_part(-w / 2 + 0.02, -0.005, d / 2, d / 2 + 0.018, 0.06, h - 0.06, door),
        box_part(0.005, w / 2 - 0.02, d / 2, d / 2 + 0.018, 0.06, h - 0.06, door),
    ], Symmetry.NONE, [Surface(-w / 2 + 0.02, w / 2 - 0.02, -d / 2 + 0.04, d / 2 - 0.02, h, 0.6, ON_CABINET)])


def _seating(rng: Rng, label: str, width: tuple[float, float]) -> Template:
    fabric = pick_color(rng, "fabric")
    w, d, seat_h = _u(rng, *width), _u(rng, 0.85, 1.0), _u(rng, 0.4, 0.47)
    back_h, back_t, arm_w, arm_h = _u(rng, 0.75, 0.9), _u(rng, 0.15, 0.25), _u(rng, 0.12, 0.22), _u(rng, 0.55, 0.65)
    y0 = -d / 2 + back_t
    return normalised(label, [
        box_part(-w / 2 + arm_w, w / 2 - arm_w, y0, d / 2, 0, seat_h, fabric),
        box_part(-w / 2, w / 2, -d / 2, y0, 0, back_h, fabric),
        box_part(-w / 2, -w / 2 + arm_w, y0, d / 2, 0, arm_h, fabric),
        box_part(w / 2 - arm_w, w / 2, y0, d / 2, 0, arm_h, fabric),
    ], Symmetry.NONE, [Surface(-w / 2 + arm_w + 0.02, w / 2 - arm_w - 0.02, y0 + 0.02, y0 + 0.45, seat_h, 0.5,
                               ("pillow",))])


def sofa(rng: Rng) -> Template:
    return _seating(rng, "sofa", (1.6, 2.2))


def armchair(rng: Rng) -> Template:
    return _seating(rng, "armchair", (0.75, 0.95))


def _table(rng: Rng, label: str, w: float, d: float, h: float, accepts: tuple[str, ...]) -> Template:
    wood, legc = pick_color(rng, "wood"), pick_color(rng, "wood" if rng.random() < 0.6 else "metal")
    t, leg, inset = _u(rng, 0.03, 0.05), _u(rng, 0.04, 0.06), _u(rng, 0.02, 0.08)
    return normalised(label, [box_part(-w / 2, w / 2, -d / 2, d / 2, h - t, h, wood),
                              *_legs(w / 2 - inset, d / 2 - inset, leg, h - t, legc)],
                      Symmetry.HALF, [Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h, 0.6, accepts)])


def coffee_table(rng: Rng) -> Template:
    return _table(rng, "coffee table", _u(rng, 0.8, 1.2), _u(rng, 0.5, 0.75), _u(rng, 0.41, 0.48), ON_TABLE)


def table(rng: Rng) -> Template:
    return _table(rng, "table", _u(rng, 1.2, 2.0), _u(rng, 0.8, 1.0), _u(rng, 0.72, 0.77), ON_TABLE)


def tv_stand(rng: Rng) -> Template:
    wood = pick_color(rng, "wood")
    w, d, h = _u(rng, 1.0, 1.5), _u(rng, 0.35, 0.45), _u(rng, 0.5, 0.6)
    return normalised("tv stand", [
        box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h - 0.03, wood),
        box_part(-w / 2, w / 2, -d / 2, d / 2 + 0.01, h - 0.03, h, wood),
    ], Symmetry.NONE, [Surface(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.03, h, 0.9, ("tv",))])


def stool(rng: Rng) -> Template:
    c = pick_color(rng, "wood")
    w, h, t, leg = _u(rng, 0.3, 0.4), _u(rng, 0.45, 0.65), _u(rng, 0.03, 0.05), 0.035
    return normalised("stool", [box_part(-w / 2, w / 2, -w / 2, w / 2, h - t, h, c),
                                *_legs(w / 2 - 0.02, w / 2 - 0.02, leg, h - t, c)], Symmetry.QUARTER)


def floor_plant(rng: Rng) -> Template:
    pw, ph, fw, fh = _u(rng, 0.25, 0.4), _u(rng, 0.25, 0.4), _u(rng, 0.4, 0.7), _u(rng, 0.4, 0.9)
    return normalised("plant", [
        box_part(-pw / 2, pw / 2, -pw / 2, pw / 2, 0, ph, pick_color(rng, "ceramic")),
        box_part(-fw / 2, fw / 2, -fw / 2, fw / 2, ph, ph + fh, pick_color(rng, "leaf"), density=0.7),
    ], Symmetry.QUARTER)


def trash_can(rng: Rng) -> Template:
    w, h = _u(rng, 0.25, 0.35), _u(rng, 0.3, 0.5)
    return normalised("trash can", [box_part(-w / 2, w / 2, -w / 2, w / 2, 0, h, pick_color(rng, "plastic"))],
                      Symmetry.QUARTER)


def floor_lamp(rng: Rng) -> Template:
    metal = pick_color(rng, "metal")
    bw, pole, sw, sh = _u(rng, 0.25, 0.35), _u(rng, 1.2, 1.5), _u(rng, 0.3, 0.45), _u(rng, 0.25, 0.35)
    return normalised("lamp", [
        box_part(-bw / 2, bw / 2, -bw / 2, bw / 2, 0, 0.03, metal),
        box_part(-0.015, 0.015, -0.015, 0.015, 0.03, 0.03 + pole, metal),
        box_part(-sw / 2, sw / 2, -sw / 2, sw / 2, 0.03 + pole, 0.03 + pole + sh, pick_color(rng, "linen")),
    ], Symmetry.QUARTER)


FURNITURE_BUILDERS: dict[str, Builder] = {
    "bed": bed, "nightstand": nightstand, "wardrobe": wardrobe, "desk": desk, "chair": chair,
    "bookshelf": bookshelf, "cabinet": cabinet, "sofa": sofa, "armchair": armchair, "coffee_table": coffee_table,
    "table": table, "tv_stand": tv_stand, "stool": stool, "floor_plant": floor_plant, "trash_can": trash_can,
    "floor_lamp": floor_lamp,
}


# ---------------------------------------------------------------- wall items (frame: y = 0 on the wall face)

def door(rng: Rng) -> Template:
    leaf, frame = pick_color(rng, "wood"), pick_color(rng, "frame")
    w, h, jamb = _u(rng, 0.8, 1.0), _u(rng, 2.0, 2.1), 0.06
    return normalised("door", [
        box_part(-w / 2, w / 2, -0.02, 0.02, 0, h, leaf),
        box_part(-w / 2 - jamb, -w / 2, -0.03, 0.03, 0, h + jamb, frame),
        box_part(w / 2, w / 2 + jamb, -0.03, 0.03, 0, h + jamb, frame),
        box_part(-w / 2, w / 2, -0.03, 0.03, h, h + jamb, frame),
    ], Symmetry.NONE, back_offset=-0.03)


def window(rng: Rng) -> Template:
    frame, glass = pick_color(rng, "frame"), pick_color(rng, "glass")
    w, h, bar = _u(rng, 0.8, 1.6), _u(rng, 1.0, 1.4), 0.05
    return normalised("window", [
        box_part(-w / 2, w / 2, -0.05, 0.0, bar, h - bar, glass, density=0.15, faces=FACE_PY),
        box_part(-w / 2, w / 2, -0.05, 0.03, 0, bar, frame),
        box_part(-w / 2, w / 2, -0.05, 0.03, h - bar, h, frame),
        box_part(-w / 2, -w / 2 + bar, -0.05, 0.03, bar, h - bar, frame),
        box_part(w / 2 - bar, w / 2, -0.05, 0.03, bar, h - bar, frame),
    ], Symmetry.NONE, back_offset=-0.05)


def curtain(rng: Rng, height: float) -> Template:
    w, t, gap = _u(rng, 0.3, 0.6), _u(rng, 0.03, 0.06), _u(rng, 0.02, 0.06)
    return normalised("curtain", [box_part(-w / 2, w / 2, 0, t, 0, height, pick_color(rng, "fabric"))],
                      Symmetry.NONE, back_offset=gap)


def picture(rng: Rng) -> Template:
    frame, art = pick_color(rng, "frame"), pick_color(rng, "art", jitter=0.1)
    w, h, t = _u(rng, 0.3, 1.0), _u(rng, 0.3, 0.8), _u(rng, 0.02, 0.04)
    return normalised("picture", [
        box_part(-w / 2, w / 2, 0, t, 0, h, frame),
        box_part(-w / 2 + 0.03, w / 2 - 0.03, t, t + 0.005, 0.03, h - 0.03, art),
    ], Symmetry.NONE, back_offset=_u(rng, 0.0, 0.01))


def mirror(rng: Rng) -> Template:
    frame, glass = pick_color(rng, "frame"), pick_color(rng, "glass")
    w, h = _u(rng, 0.4, 0.7), _u(rng, 0.6, 1.1)
    return normalised("mirror", [
        box_part(-w / 2, w / 2, 0, 0.02, 0, h, frame),
        box_part(-w / 2 + 0.02, w / 2 - 0.02, 0.02, 0.025, 0.02, h - 0.02, glass, faces=FACE_PY),
    ], Symmetry.NONE, back_offset=_u(rng, 0.0, 0.01))


def clock(rng: Rng) -> Template:
    w, t = _u(rng, 0.25, 0.35), _u(rng, 0.04, 0.06)
    return normalised("clock", [box_part(-w / 2, w / 2, 0, t, 0, w, pick_color(rng, "plastic"), )],
                      Symmetry.NONE, back_offset=0.005)


HANGING_BUILDERS: dict[str, Builder] = {"picture": picture, "mirror": mirror, "clock": clock}
