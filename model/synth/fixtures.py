"""Builders for the v3 room types: kitchen, bathroom and hallway fixtures, from box parts.

Same conventions as :mod:`catalog` (object frame: x along the object, +y its front, z up;
labels are 3DSSG classes). Together with the catalog they cover every ScanNet-18 class:
counter, refrigerator, toilet, sink, bathtub and shower curtain are built here.
"""

from __future__ import annotations

import numpy as np

from .catalog import Builder, _legs, _u
from .colors import pick_color
from .parts import Part, Surface, Symmetry, Template, box_part, normalised

Rng = np.random.Generator

ON_COUNTER = ("microwave", "kettle", "bottle", "cup", "plate", "plant_small", "box", "vase")
ON_VANITY = ("bottle", "cup", "box", "plant_small")
ON_TANK = ("bottle", "box", "plant_small")


def _fronts(w: float, y: float, z0: float, z1: float, count: int, color, t: float = 0.018) -> list[Part]:
    """``count`` door fronts side by side on the face y = ``y`` of a carcass ``w`` wide."""
    edges = np.linspace(-w / 2 + 0.01, w / 2 - 0.01, count + 1)
    return [box_part(float(a) + 0.003, float(b) - 0.003, y, y + t, z0, z1, color) for a, b in zip(edges[:-1], edges[1:],
                                                                                                 strict=True)]


# ---------------------------------------------------------------- kitchen

def counter(rng: Rng) -> Template:
    """A kitchen base run: plinth, carcass with door fronts, worktop, sometimes a backsplash."""
    body, front, top = pick_color(rng, "wood"), pick_color(rng, "wood"), pick_color(rng, "ceramic")
    w, d, h, top_t = _u(rng, 1.2, 3.0), _u(rng, 0.56, 0.65), _u(rng, 0.86, 0.93), _u(rng, 0.025, 0.05)
    plinth = _u(rng, 0.08, 0.12)
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2 - 0.06, 0, plinth, body),
             box_part(-w / 2, w / 2, -d / 2, d / 2 - 0.02, plinth, h - top_t, body),
             *_fronts(w, d / 2 - 0.02, plinth + 0.01, h - top_t - 0.01, max(1, round(w / 0.5)), front, 0.018),
             box_part(-w / 2, w / 2, -d / 2, d / 2 + 0.01, h - top_t, h, top)]
    back = -d / 2
    if rng.random() < 0.5:
        splash = _u(rng, 0.05, 0.5)
        parts.append(box_part(-w / 2, w / 2, -d / 2, -d / 2 + 0.015, h, h + splash, top))
        back += 0.015
    return normalised("counter", parts, Symmetry.NONE,
                      [Surface(-w / 2 + 0.03, w / 2 - 0.03, back + 0.02, d / 2 - 0.03, h, 0.45, ON_COUNTER)])


def refrigerator(rng: Rng) -> Template:
    body, handle = pick_color(rng, "plastic" if rng.random() < 0.6 else "metal"), pick_color(rng, "metal")
    w, d, h = _u(rng, 0.6, 0.85), _u(rng, 0.62, 0.75), _u(rng, 1.55, 1.95)
    split = h * _u(rng, 0.62, 0.72)
    t = 0.04
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2 - t, 0, h, body),
             box_part(-w / 2, w / 2, d / 2 - t, d / 2, 0.02, split - 0.01, body),
             box_part(-w / 2, w / 2, d / 2 - t, d / 2, split + 0.01, h - 0.01, body)]
    hx = w / 2 - 0.06
    parts += [box_part(hx - 0.02, hx, d / 2, d / 2 + 0.035, split - 0.45, split - 0.1, handle),
              box_part(hx - 0.02, hx, d / 2, d / 2 + 0.035, split + 0.08, split + 0.3, handle)]
    return normalised("refrigerator", parts, Symmetry.NONE,
                      [Surface(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.06, h, 0.35, ("box", "bottle"))])


def stove(rng: Rng) -> Template:
    body, door, burner = pick_color(rng, "metal"), pick_color(rng, "screen"), pick_color(rng, "screen")
    w, d, h = _u(rng, 0.5, 0.76), _u(rng, 0.58, 0.65), _u(rng, 0.86, 0.93)
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2 - 0.02, 0, h, body),
             box_part(-w / 2 + 0.04, w / 2 - 0.04, d / 2 - 0.02, d / 2, 0.12, h - 0.2, door)]
    r = min(w, d) * 0.22
    for x in (-w / 4, w / 4):
        for y in (-d / 4, d / 4):
            parts.append(box_part(x - r / 2, x + r / 2, y - r / 2, y + r / 2, h, h + 0.012, burner))
    if rng.random() < 0.6:
        parts.append(box_part(-w / 2, w / 2, -d / 2, -d / 2 + 0.05, h, h + _u(rng, 0.08, 0.2), body))
    return normalised("stove", parts, Symmetry.NONE)


def microwave(rng: Rng) -> Template:
    body, glass = pick_color(rng, "metal"), pick_color(rng, "screen")
    w, d, h = _u(rng, 0.44, 0.56), _u(rng, 0.32, 0.42), _u(rng, 0.25, 0.33)
    return normalised("microwave", [
        box_part(-w / 2, w / 2, -d / 2, d / 2 - 0.01, 0, h, body),
        box_part(-w / 2 + 0.03, w / 2 * 0.45, d / 2 - 0.01, d / 2, 0.03, h - 0.03, glass),
    ], Symmetry.NONE)


def kettle(rng: Rng) -> Template:
    c = pick_color(rng, "metal" if rng.random() < 0.5 else "plastic")
    w, h = _u(rng, 0.14, 0.2), _u(rng, 0.18, 0.26)
    return normalised("kettle", [
        box_part(-w / 2, w / 2, -w / 2, w / 2, 0, h, c),
        box_part(-0.015, 0.015, -w / 2 - 0.04, -w / 2, h * 0.3, h * 0.9, c),
    ], Symmetry.NONE)


def kitchen_cabinet(rng: Rng) -> Template:
    """An upper cabinet hung on the wall (frame: y = 0 on the wall face)."""
    body, front = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, h = _u(rng, 0.6, 2.0), _u(rng, 0.3, 0.36), _u(rng, 0.55, 0.9)
    return normalised("kitchen cabinet", [box_part(-w / 2, w / 2, 0, d - 0.018, 0, h, body),
                                          *_fronts(w, d - 0.018, 0.005, h - 0.005, max(1, round(w / 0.45)), front)],
                      Symmetry.NONE, back_offset=0.003)


def sink(rng: Rng, kitchen: bool = True) -> Template:
    """A basin standing on a worktop (hollow: bottom and four sides) with a tap at its back."""
    c, tap = pick_color(rng, "metal" if kitchen and rng.random() < 0.6 else "ceramic"), pick_color(rng, "metal")
    w = _u(rng, 0.45, 0.65) if kitchen else _u(rng, 0.38, 0.52)
    d, h, t = _u(rng, 0.35, 0.48), _u(rng, 0.12, 0.2), 0.02
    tap_h = _u(rng, 0.15, 0.3)
    return normalised("sink", [
        box_part(-w / 2, w / 2, -d / 2, d / 2, 0, t, c),
        box_part(-w / 2, -w / 2 + t, -d / 2, d / 2, t, h, c), box_part(w / 2 - t, w / 2, -d / 2, d / 2, t, h, c),
        box_part(-w / 2 + t, w / 2 - t, -d / 2, -d / 2 + t, t, h, c),
        box_part(-w / 2 + t, w / 2 - t, d / 2 - t, d / 2, t, h, c),
        box_part(-0.015, 0.015, -d / 2 - 0.05, -d / 2 - 0.02, 0, tap_h, tap),
        box_part(-0.015, 0.015, -d / 2 - 0.02, -d / 2 + 0.1, tap_h - 0.03, tap_h, tap),
    ], Symmetry.NONE)


def bathroom_sink(rng: Rng) -> Template:
    return sink(rng, kitchen=False)


def wall_sink(rng: Rng) -> Template:
    """A wall-hung basin (frame: y = 0 on the wall face)."""
    template = sink(rng, kitchen=False)
    return normalised("sink", list(template.parts), Symmetry.NONE, back_offset=0.0)


# ---------------------------------------------------------------- bathroom

def toilet(rng: Rng) -> Template:
    """Pedestal, bowl, seat and a cistern at the back, the back against the wall."""
    c, seat = pick_color(rng, "ceramic"), pick_color(rng, "ceramic" if rng.random() < 0.7 else "plastic")
    bw, bd, bowl_z = _u(rng, 0.34, 0.4), _u(rng, 0.42, 0.52), _u(rng, 0.36, 0.42)
    tw, td, th = _u(rng, 0.34, 0.44), _u(rng, 0.15, 0.22), _u(rng, 0.3, 0.4)
    y_tank = -bd / 2 - td * 0.6
    parts = [box_part(-0.11, 0.11, -bd / 2 + 0.05, bd / 2 - 0.1, 0, bowl_z - 0.12, c),
             box_part(-bw / 2, bw / 2, -bd / 2, bd / 2, bowl_z - 0.12, bowl_z, c),
             box_part(-bw / 2, bw / 2, -bd / 2 + 0.04, bd / 2, bowl_z, bowl_z + 0.03, seat),
             box_part(-tw / 2, tw / 2, y_tank - td / 2, y_tank + td / 2, bowl_z - 0.02, bowl_z - 0.02 + th, c)]
    top = bowl_z - 0.02 + th
    return normalised("toilet", parts, Symmetry.NONE,
                      [Surface(-tw / 2 + 0.02, tw / 2 - 0.02, y_tank - td / 2 + 0.02, y_tank + td / 2 - 0.02, top, 0.4,
                               ON_TANK)])


def bathtub(rng: Rng) -> Template:
    """A hollow tub: bottom and four rims down to the floor (an apron); its long side faces the room."""
    c = pick_color(rng, "ceramic")
    w, d, h, t = _u(rng, 1.4, 1.8), _u(rng, 0.68, 0.82), _u(rng, 0.45, 0.6), _u(rng, 0.06, 0.1)
    return normalised("bathtub", [
        box_part(-w / 2 + t, w / 2 - t, -d / 2 + t, d / 2 - t, 0, _u(rng, 0.08, 0.15), c),
        box_part(-w / 2, -w / 2 + t, -d / 2, d / 2, 0, h, c), box_part(w / 2 - t, w / 2, -d / 2, d / 2, 0, h, c),
        box_part(-w / 2 + t, w / 2 - t, -d / 2, -d / 2 + t, 0, h, c),
        box_part(-w / 2 + t, w / 2 - t, d / 2 - t, d / 2, 0, h, c),
    ], Symmetry.NONE)


def shower_curtain(rng: Rng, length: float, height: float) -> Template:
    """A curtain hung over a tub's front rim: a thin sheet ``length`` long (drawn open or shut)."""
    t = _u(rng, 0.01, 0.03)
    return normalised("shower curtain", [box_part(-length / 2, length / 2, -t / 2, t / 2, 0, height,
                                                  pick_color(rng, "plastic" if rng.random() < 0.5 else "linen"))],
                      Symmetry.NONE)


def bath_cabinet(rng: Rng) -> Template:
    """A vanity unit: carcass, doors, top; a basin goes on it."""
    body, front = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, h = _u(rng, 0.6, 1.2), _u(rng, 0.42, 0.55), _u(rng, 0.78, 0.9)
    return normalised("bath cabinet", [box_part(-w / 2, w / 2, -d / 2, d / 2 - 0.02, 0.08, h, body),
                                       box_part(-w / 2 + 0.03, w / 2 - 0.03, -d / 2, d / 2 - 0.06, 0, 0.08, body),
                                       *_fronts(w, d / 2 - 0.02, 0.1, h - 0.03, 2 if w > 0.8 else 1, front)],
                      Symmetry.NONE, [Surface(-w / 2 + 0.02, w / 2 - 0.02, -d / 2 + 0.06, d / 2 - 0.03, h, 0.5, ON_VANITY)])


def washing_machine(rng: Rng) -> Template:
    body, door = pick_color(rng, "plastic"), pick_color(rng, "glass")
    w, d, h = _u(rng, 0.58, 0.62), _u(rng, 0.55, 0.65), _u(rng, 0.82, 0.88)
    r = w * _u(rng, 0.55, 0.65)
    return normalised("washing machine", [
        box_part(-w / 2, w / 2, -d / 2, d / 2 - 0.03, 0, h, body),
        box_part(-r / 2, r / 2, d / 2 - 0.03, d / 2, h * 0.2, h * 0.2 + r, door),
    ], Symmetry.NONE, [Surface(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.06, h, 0.5, ("box", "bottle"))])


def towel(rng: Rng) -> Template:
    """A towel on a rail (frame: y = 0 on the wall face)."""
    w, t, h = _u(rng, 0.3, 0.65), _u(rng, 0.02, 0.05), _u(rng, 0.35, 0.8)
    return normalised("towel", [box_part(-w / 2, w / 2, 0, t, 0, h, pick_color(rng, "linen" if rng.random() < 0.5
                                                                              else "fabric"))],
                      Symmetry.NONE, back_offset=_u(rng, 0.02, 0.06))


def radiator(rng: Rng) -> Template:
    """A panel radiator low on a wall (frame: y = 0 on the wall face)."""
    w, t, h = _u(rng, 0.5, 1.4), _u(rng, 0.06, 0.12), _u(rng, 0.4, 0.65)
    return normalised("radiator", [box_part(-w / 2, w / 2, 0, t, 0, h, pick_color(rng, "ceramic"))],
                      Symmetry.NONE, back_offset=_u(rng, 0.03, 0.06))


# ---------------------------------------------------------------- hallway

def shoe_rack(rng: Rng) -> Template:
    """Low open shelves (shoes on it are unlabelled clutter, see clutter.py)."""
    wood = pick_color(rng, "wood" if rng.random() < 0.6 else "metal")
    w, d, h, t = _u(rng, 0.6, 1.2), _u(rng, 0.28, 0.38), _u(rng, 0.4, 1.0), 0.02
    boards = int(rng.integers(2, 5))
    levels = np.linspace(0.03, h - t, boards)
    parts = [box_part(-w / 2, -w / 2 + t, -d / 2, d / 2, 0, h, wood), box_part(w / 2 - t, w / 2, -d / 2, d / 2, 0, h, wood)]
    surfaces = []
    for i, z in enumerate(levels):
        parts.append(box_part(-w / 2 + t, w / 2 - t, -d / 2, d / 2, float(z), float(z) + t, wood))
        clearance = (levels[i + 1] - z - t - 0.01) if i + 1 < boards else 0.4
        surfaces.append(Surface(-w / 2 + t + 0.01, w / 2 - t - 0.01, -d / 2 + 0.01, d / 2 - 0.01, float(z) + t,
                                float(clearance), ()))
    return normalised("shoe rack", parts, Symmetry.NONE, surfaces)


def bench(rng: Rng) -> Template:
    c = pick_color(rng, "wood")
    w, d, h, t = _u(rng, 0.8, 1.6), _u(rng, 0.3, 0.45), _u(rng, 0.4, 0.5), _u(rng, 0.03, 0.06)
    if rng.random() < 0.5:
        legs = _legs(w / 2 - 0.03, d / 2 - 0.02, 0.045, h - t, c)
    else:
        legs = [box_part(-w / 2 + 0.05, -w / 2 + 0.08, -d / 2 + 0.02, d / 2 - 0.02, 0, h - t, c),
                box_part(w / 2 - 0.08, w / 2 - 0.05, -d / 2 + 0.02, d / 2 - 0.02, 0, h - t, c)]
    return normalised("bench", [box_part(-w / 2, w / 2, -d / 2, d / 2, h - t, h, c), *legs], Symmetry.HALF,
                      [Surface(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.03, h, 0.5, ("box",))])


FIXTURE_BUILDERS: dict[str, Builder] = {
    "counter": counter, "refrigerator": refrigerator, "stove": stove, "toilet": toilet, "bathtub": bathtub,
    "bath_cabinet": bath_cabinet, "washing_machine": washing_machine, "shoe_rack": shoe_rack, "bench": bench,
}
SMALL_FIXTURES: dict[str, Builder] = {"microwave": microwave, "kettle": kettle, "sink": sink,
                                      "bathroom_sink": bathroom_sink}
WALL_FIXTURES: dict[str, Builder] = {"kitchen_cabinet": kitchen_cabinet, "towel": towel, "radiator": radiator,
                                     "wall_sink": wall_sink}
