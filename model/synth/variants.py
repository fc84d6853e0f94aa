"""Other constructions of the same classes, so a label is not one recipe (generator v3).

``VARIANTS[name]`` = (train variants, held-out variants) for the builder ``name`` of
:mod:`catalog` / :mod:`fixtures`. With ``SynthConfig.variant_probability`` p, a piece is built
by a random train variant with probability p and by the v2 recipe otherwise; the
``"heldout"`` style family always builds the held-out variant where a class has one, so the
style test sees constructions the training stream never drew.
"""

from __future__ import annotations

from .catalog import ON_CABINET, ON_DESK, ON_TABLE, Builder, Rng, _legs, _u
from .colors import pick_color
from .parts import Part, Surface, Symmetry, Template, box_part, normalised


def _seat_and_back(w: float, d: float, seat_h: float, seat_t: float, back_h: float, back_t: float, c,
                   back_gap: float = 0.0) -> list[Part]:
    return [box_part(-w / 2, w / 2, -d / 2, d / 2, seat_h - seat_t, seat_h, c),
            box_part(-w / 2, w / 2, -d / 2, -d / 2 + back_t, seat_h + back_gap, seat_h + back_gap + back_h, c)]


# ---------------------------------------------------------------- chairs

def chair_with_arms(rng: Rng) -> Template:
    c, legc = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, seat_h, seat_t = _u(rng, 0.5, 0.6), _u(rng, 0.45, 0.55), _u(rng, 0.42, 0.48), _u(rng, 0.04, 0.07)
    arm_h, arm_w, leg = _u(rng, 0.2, 0.26), 0.05, 0.04
    parts = _seat_and_back(w, d, seat_h, seat_t, _u(rng, 0.35, 0.5), 0.05, c)
    for sx in (-1, 1):
        x0, x1 = (-w / 2, -w / 2 + arm_w) if sx < 0 else (w / 2 - arm_w, w / 2)
        parts += [box_part(x0, x1, -d / 2 + 0.05, d / 2 - 0.02, seat_h + arm_h - 0.03, seat_h + arm_h, c),
                  box_part(x0, x1, d / 2 - 0.07, d / 2 - 0.02, seat_h, seat_h + arm_h - 0.03, c)]
    return normalised("chair", parts + _legs(w / 2 - 0.01, d / 2 - 0.01, leg, seat_h - seat_t, legc), Symmetry.NONE)


def office_chair(rng: Rng) -> Template:
    """Five-star base (as a cross), gas column, seat, and a back on a post."""
    fabric, metal = pick_color(rng, "fabric"), pick_color(rng, "metal")
    w, d, seat_h, seat_t = _u(rng, 0.46, 0.56), _u(rng, 0.45, 0.52), _u(rng, 0.44, 0.54), _u(rng, 0.06, 0.1)
    base, gap = _u(rng, 0.55, 0.68), _u(rng, 0.03, 0.1)
    parts = [box_part(-base / 2, base / 2, -0.03, 0.03, 0.02, 0.07, metal),
             box_part(-0.03, 0.03, -base / 2, base / 2, 0.02, 0.07, metal),
             box_part(-0.025, 0.025, -0.025, 0.025, 0.07, seat_h - seat_t, metal),
             *_seat_and_back(w, d, seat_h, seat_t, _u(rng, 0.4, 0.6), 0.06, fabric, gap),
             box_part(-0.03, 0.03, -d / 2 - 0.02, -d / 2 + 0.02, seat_h - seat_t, seat_h + gap, metal)]
    for sx in (-1, 1):
        parts.append(box_part(sx * base / 2 - 0.03, sx * base / 2 + 0.03, -0.03, 0.03, 0, 0.02, metal))
        parts.append(box_part(-0.03, 0.03, sx * base / 2 - 0.03, sx * base / 2 + 0.03, 0, 0.02, metal))
    return normalised("chair", parts, Symmetry.NONE)


def sled_chair(rng: Rng) -> Template:
    """Held out: two floor runners with side frames instead of legs."""
    c, metal = pick_color(rng, "plastic"), pick_color(rng, "metal")
    w, d, seat_h, seat_t = _u(rng, 0.44, 0.52), _u(rng, 0.46, 0.54), _u(rng, 0.43, 0.48), _u(rng, 0.02, 0.04)
    parts = _seat_and_back(w, d, seat_h, seat_t, _u(rng, 0.35, 0.45), 0.03, c, _u(rng, 0.0, 0.08))
    for sx in (-1, 1):
        x = sx * (w / 2 - 0.02)
        parts += [box_part(x - 0.015, x + 0.015, -d / 2, d / 2, 0, 0.02, metal),
                  box_part(x - 0.015, x + 0.015, d / 2 - 0.05, d / 2 - 0.02, 0.02, seat_h - seat_t, metal),
                  box_part(x - 0.015, x + 0.015, -d / 2 + 0.02, -d / 2 + 0.05, 0.02, seat_h - seat_t, metal)]
    return normalised("chair", parts, Symmetry.NONE)


# ---------------------------------------------------------------- tables

def _top(rng: Rng, w: float, d: float, h: float) -> tuple[Part, float, tuple]:
    wood = pick_color(rng, "wood")
    t = _u(rng, 0.03, 0.06)
    return box_part(-w / 2, w / 2, -d / 2, d / 2, h - t, h, wood), t, wood


def _table_surface(w: float, d: float, h: float) -> list[Surface]:
    return [Surface(-w / 2 + 0.05, w / 2 - 0.05, -d / 2 + 0.05, d / 2 - 0.05, h, 0.6, ON_TABLE)]


def pedestal_table(rng: Rng) -> Template:
    w, d, h = _u(rng, 0.9, 1.5), _u(rng, 0.8, 1.0), _u(rng, 0.72, 0.77)
    top, t, wood = _top(rng, w, d, h)
    col, foot = _u(rng, 0.08, 0.16), _u(rng, 0.45, 0.7) * min(w, d)
    return normalised("table", [top, box_part(-col / 2, col / 2, -col / 2, col / 2, 0.04, h - t, wood),
                                box_part(-foot / 2, foot / 2, -foot / 2, foot / 2, 0, 0.04, wood)],
                      Symmetry.HALF, _table_surface(w, d, h))


def panel_table(rng: Rng) -> Template:
    w, d, h = _u(rng, 1.2, 2.0), _u(rng, 0.8, 1.0), _u(rng, 0.72, 0.77)
    top, t, wood = _top(rng, w, d, h)
    inset, pt = _u(rng, 0.0, 0.15), _u(rng, 0.03, 0.06)
    return normalised("table", [top,
                                box_part(-w / 2 + inset, -w / 2 + inset + pt, -d / 2 + 0.05, d / 2 - 0.05, 0, h - t, wood),
                                box_part(w / 2 - inset - pt, w / 2 - inset, -d / 2 + 0.05, d / 2 - 0.05, 0, h - t, wood)],
                      Symmetry.HALF, _table_surface(w, d, h))


def trestle_table(rng: Rng) -> Template:
    """Held out: two trestles (post on a foot bar) joined by a stretcher."""
    w, d, h = _u(rng, 1.4, 2.2), _u(rng, 0.8, 1.0), _u(rng, 0.72, 0.77)
    top, t, wood = _top(rng, w, d, h)
    parts = [top]
    for sx in (-1, 1):
        x = sx * (w / 2 - _u(rng, 0.15, 0.3))
        parts += [box_part(x - 0.04, x + 0.04, -d / 2 + 0.1, d / 2 - 0.1, 0, 0.06, wood),
                  box_part(x - 0.04, x + 0.04, -0.05, 0.05, 0.06, h - t, wood)]
    xs = w / 2 - 0.35
    parts.append(box_part(-xs, xs, -0.03, 0.03, 0.25, 0.32, wood))
    return normalised("table", parts, Symmetry.HALF, _table_surface(w, d, h))


# ---------------------------------------------------------------- beds, sofas, storage

def platform_bed(rng: Rng) -> Template:
    wood, linen = pick_color(rng, "wood"), pick_color(rng, "linen")
    w, length = _u(rng, 0.9, 1.9), _u(rng, 1.95, 2.2)
    base_h, matt_h, lip = _u(rng, 0.1, 0.2), _u(rng, 0.15, 0.28), _u(rng, 0.03, 0.12)
    top = base_h + matt_h
    parts = [box_part(-w / 2 - lip, w / 2 + lip, -length / 2 - lip, length / 2 + lip, 0, base_h, wood),
             box_part(-w / 2, w / 2, -length / 2, length / 2, base_h, top, linen)]
    if rng.random() < 0.5:
        parts.append(box_part(-w / 2 - lip, w / 2 + lip, -length / 2 - lip - 0.05, -length / 2 - lip, 0,
                              top + _u(rng, 0.2, 0.5), wood))
    return normalised("bed", parts, Symmetry.NONE,
                      [Surface(-w / 2 + 0.08, w / 2 - 0.08, -length / 2 + 0.05, -length / 2 + 0.6, top, 0.5, ("pillow",))])


def footboard_bed(rng: Rng) -> Template:
    """Held out: head- and footboard on posts, the frame raised on legs."""
    wood, linen = pick_color(rng, "wood"), pick_color(rng, "linen")
    w, length = _u(rng, 0.9, 1.8), _u(rng, 1.95, 2.15)
    leg_h, frame_h, matt_h, t = _u(rng, 0.12, 0.25), 0.12, _u(rng, 0.15, 0.25), 0.05
    head_h, foot_h = _u(rng, 0.9, 1.3), _u(rng, 0.5, 0.75)
    y0, y1 = -length / 2 + t, length / 2 - t
    top = leg_h + frame_h + matt_h
    return normalised("bed", [
        box_part(-w / 2, w / 2, y0, y1, leg_h, leg_h + frame_h, wood),
        box_part(-w / 2 + 0.03, w / 2 - 0.03, y0 + 0.02, y1 - 0.02, leg_h + frame_h, top, linen),
        box_part(-w / 2, w / 2, -length / 2, y0, 0, head_h, wood),
        box_part(-w / 2, w / 2, y1, length / 2, 0, foot_h, wood),
        *[box_part(sx * (w / 2 - 0.05) - 0.03, sx * (w / 2 - 0.05) + 0.03, y - 0.03, y + 0.03, 0, leg_h, wood)
          for sx in (-1, 1) for y in (y0 + 0.05, y1 - 0.05)],
    ], Symmetry.NONE, [Surface(-w / 2 + 0.08, w / 2 - 0.08, y0 + 0.05, y0 + 0.6, top, 0.5, ("pillow",))])


def armless_sofa(rng: Rng) -> Template:
    fabric = pick_color(rng, "fabric")
    w, d, seat_h = _u(rng, 1.4, 2.2), _u(rng, 0.75, 0.95), _u(rng, 0.38, 0.46)
    back_h, back_t = _u(rng, 0.65, 0.85), _u(rng, 0.12, 0.22)
    y0 = -d / 2 + back_t
    return normalised("sofa", [box_part(-w / 2, w / 2, y0, d / 2, 0.08, seat_h, fabric),
                               box_part(-w / 2, w / 2, -d / 2, y0, 0.08, back_h, fabric),
                               *_legs(w / 2 - 0.02, d / 2 - 0.02, 0.04, 0.08, pick_color(rng, "wood"))],
                      Symmetry.NONE, [Surface(-w / 2 + 0.05, w / 2 - 0.05, y0 + 0.02, y0 + 0.45, seat_h, 0.5, ("pillow",))])


def sectional_sofa(rng: Rng) -> Template:
    """Held out: an L-shaped sofa with a chaise reaching forward on one side."""
    fabric = pick_color(rng, "fabric")
    w, d, seat_h = _u(rng, 2.0, 2.8), _u(rng, 0.85, 1.0), _u(rng, 0.4, 0.46)
    back_h, back_t, arm_w, chaise = _u(rng, 0.75, 0.9), _u(rng, 0.15, 0.25), _u(rng, 0.12, 0.2), _u(rng, 0.6, 0.9)
    cw = _u(rng, 0.7, 0.9)
    side = 1 if rng.random() < 0.5 else -1
    cx0, cx1 = sorted((side * (w / 2 - arm_w), side * (w / 2 - arm_w - cw)))
    y0 = -d / 2 + back_t
    parts = [box_part(-w / 2 + arm_w, w / 2 - arm_w, y0, d / 2, 0, seat_h, fabric),
             box_part(-w / 2, w / 2, -d / 2, y0, 0, back_h, fabric),
             box_part(cx0, cx1, d / 2, d / 2 + chaise, 0, seat_h, fabric),
             box_part(-w / 2, -w / 2 + arm_w, y0, d / 2 + (chaise if side < 0 else 0), 0, _u(rng, 0.55, 0.65), fabric),
             box_part(w / 2 - arm_w, w / 2, y0, d / 2 + (chaise if side > 0 else 0), 0, _u(rng, 0.55, 0.65), fabric)]
    return normalised("sofa", parts, Symmetry.NONE,
                      [Surface(-w / 2 + arm_w + 0.02, w / 2 - arm_w - 0.02, y0 + 0.02, y0 + 0.45, seat_h, 0.5, ("pillow",))])


def drawer_cabinet(rng: Rng) -> Template:
    wood, front = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, h = _u(rng, 0.5, 1.2), _u(rng, 0.4, 0.6), _u(rng, 0.6, 1.3)
    n = int(rng.integers(3, 6))
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h, wood)]
    edges = [0.06 + (h - 0.09) * k / n for k in range(n + 1)]
    parts += [box_part(-w / 2 + 0.02, w / 2 - 0.02, d / 2, d / 2 + 0.02, a + 0.004, b - 0.004, front)
              for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return normalised("cabinet", parts, Symmetry.NONE,
                      [Surface(-w / 2 + 0.02, w / 2 - 0.02, -d / 2 + 0.04, d / 2 - 0.02, h, 0.6, ON_CABINET)])


def open_cabinet(rng: Rng) -> Template:
    """Held out: a low cabinet without doors, a board inside (its contents are left to clutter)."""
    wood = pick_color(rng, "wood")
    w, d, h, t = _u(rng, 0.6, 1.4), _u(rng, 0.35, 0.5), _u(rng, 0.5, 0.9), 0.02
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, t, wood), box_part(-w / 2, w / 2, -d / 2, d / 2, h - t, h, wood),
             box_part(-w / 2, -w / 2 + t, -d / 2, d / 2, t, h - t, wood), box_part(w / 2 - t, w / 2, -d / 2, d / 2, t, h - t, wood),
             box_part(-w / 2 + t, w / 2 - t, -d / 2, -d / 2 + t, t, h - t, wood),
             box_part(-w / 2 + t, w / 2 - t, -d / 2 + t, d / 2, h / 2 - t / 2, h / 2 + t / 2, wood)]
    return normalised("cabinet", parts, Symmetry.NONE,
                      [Surface(-w / 2 + 0.02, w / 2 - 0.02, -d / 2 + 0.04, d / 2 - 0.02, h, 0.6, ON_CABINET)])


def tapered_trash_can(rng: Rng) -> Template:
    """Wider at the top: three stacked slabs approximate the frustum."""
    c = pick_color(rng, "plastic" if rng.random() < 0.6 else "metal")
    w, h, flare = _u(rng, 0.22, 0.32), _u(rng, 0.3, 0.55), _u(rng, 1.1, 1.3)
    parts = []
    for k in range(3):
        s = w * (1 + (flare - 1) * k / 2)
        parts.append(box_part(-s / 2, s / 2, -s / 2, s / 2, h * k / 3, h * (k + 1) / 3, c))
    return normalised("trash can", parts, Symmetry.QUARTER)


def lidded_trash_can(rng: Rng) -> Template:
    """Held out: a pedal bin, body plus a wider lid."""
    c, lid = pick_color(rng, "metal"), pick_color(rng, "plastic")
    w, d, h = _u(rng, 0.25, 0.35), _u(rng, 0.22, 0.32), _u(rng, 0.35, 0.65)
    return normalised("trash can", [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h - 0.03, c),
                                    box_part(-w / 2 - 0.01, w / 2 + 0.01, -d / 2 - 0.01, d / 2 + 0.01, h - 0.03, h, lid),
                                    box_part(-0.05, 0.05, d / 2, d / 2 + 0.04, 0, 0.02, lid)], Symmetry.NONE)


def drawer_desk(rng: Rng) -> Template:
    wood, front = pick_color(rng, "wood"), pick_color(rng, "wood")
    w, d, h, t = _u(rng, 1.0, 1.6), _u(rng, 0.55, 0.8), _u(rng, 0.72, 0.77), 0.03
    pw, side = _u(rng, 0.35, 0.45), 1 if rng.random() < 0.5 else -1
    px0, px1 = sorted((side * w / 2, side * (w / 2 - pw)))
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2, h - t, h, wood),
             box_part(px0, px1, -d / 2 + 0.02, d / 2 - 0.02, 0, h - t, wood),
             box_part(-side * w / 2 - (0 if side > 0 else 0.025), -side * w / 2 + (0.025 if side > 0 else 0),
                      -d / 2 + 0.02, d / 2 - 0.02, 0, h - t, wood)]
    parts += [box_part(px0 + 0.02, px1 - 0.02, d / 2 - 0.02, d / 2, z0, z0 + (h - t) / 3 - 0.01, front)
              for z0 in ((h - t) * k / 3 + 0.005 for k in range(3))]
    return normalised("desk", parts, Symmetry.NONE,
                      [Surface(-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.04, d / 2 - 0.05, h, 0.8, ON_DESK)])


def wall_hung_toilet(rng: Rng) -> Template:
    """Held out: no pedestal, the bowl hangs off a flush panel."""
    c = pick_color(rng, "ceramic")
    bw, bd, bowl_z = _u(rng, 0.34, 0.38), _u(rng, 0.48, 0.56), _u(rng, 0.38, 0.44)
    panel_h = _u(rng, 0.9, 1.2)
    return normalised("toilet", [
        box_part(-0.25, 0.25, -bd / 2 - 0.12, -bd / 2, 0, panel_h, pick_color(rng, "wall")),
        box_part(-bw / 2, bw / 2, -bd / 2, bd / 2, bowl_z - 0.2, bowl_z, c),
        box_part(-bw / 2, bw / 2, -bd / 2 + 0.03, bd / 2, bowl_z, bowl_z + 0.03, c),
    ], Symmetry.NONE)


def double_door_refrigerator(rng: Rng) -> Template:
    """Held out: a wide side-by-side fridge."""
    body, handle = pick_color(rng, "metal"), pick_color(rng, "metal")
    w, d, h, t = _u(rng, 0.85, 0.95), _u(rng, 0.65, 0.75), _u(rng, 1.75, 1.85), 0.04
    return normalised("refrigerator", [
        box_part(-w / 2, w / 2, -d / 2, d / 2 - t, 0, h, body),
        box_part(-w / 2, -0.005, d / 2 - t, d / 2, 0.02, h - 0.01, body),
        box_part(0.005, w / 2, d / 2 - t, d / 2, 0.02, h - 0.01, body),
        box_part(-0.05, -0.03, d / 2, d / 2 + 0.035, h * 0.35, h * 0.75, handle),
        box_part(0.03, 0.05, d / 2, d / 2 + 0.035, h * 0.35, h * 0.75, handle),
    ], Symmetry.NONE)


VARIANTS: dict[str, tuple[tuple[Builder, ...], tuple[Builder, ...]]] = {
    "chair": ((chair_with_arms, office_chair), (sled_chair,)),
    "table": ((pedestal_table, panel_table), (trestle_table,)),
    "bed": ((platform_bed,), (footboard_bed,)),
    "sofa": ((armless_sofa,), (sectional_sofa,)),
    "cabinet": ((drawer_cabinet,), (open_cabinet,)),
    "trash_can": ((tapered_trash_can,), (lidded_trash_can,)),
    "desk": ((drawer_desk,), ()),
    "toilet": ((), (wall_hung_toilet,)),
    "refrigerator": ((), (double_door_refrigerator,)),
}
