"""Unlabelled clutter: bags, clothes, boxes of junk, cables, shoes, bare plants, paper piles.

Real rooms are full of things no annotation names. v2 gave every sample a labelled object, so
a model learnt to label everything it sees (a shelf of "book"s that never ends). Clutter is
sampled like any object but is not in the graph: its points and splats carry object id -1.
Builders use the part conventions of :mod:`parts` (object frame, bottom centre at the origin).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .colors import pick_color
from .parts import Part, Symmetry, Template, box_part, normalised

Rng = np.random.Generator
LABEL = "clutter"  # never written to a graph; kept on the template for debugging and tests


def _u(rng: Rng, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _item(parts: list[Part]) -> Template:
    return normalised(LABEL, parts, Symmetry.NONE)


def bag(rng: Rng, scale: float = 1.0) -> Template:
    """A bag or backpack: a soft block with a strap arching over it."""
    c = pick_color(rng, "fabric" if rng.random() < 0.7 else "plastic")
    w, d, h = _u(rng, 0.25, 0.5) * scale, _u(rng, 0.12, 0.3) * scale, _u(rng, 0.2, 0.45) * scale
    strap_h, t = _u(rng, 0.08, 0.2) * scale, 0.02
    return _item([
        box_part(-w / 2, w / 2, -d / 2, d / 2, 0, h, c),
        box_part(-w / 4 - t, -w / 4, -t, t, h, h + strap_h, c),
        box_part(w / 4, w / 4 + t, -t, t, h, h + strap_h, c),
        box_part(-w / 4 - t, w / 4 + t, -t, t, h + strap_h, h + strap_h + t, c),
    ])


def clothes(rng: Rng, scale: float = 1.0) -> Template:
    """A heap of clothes: a few flat, overlapping slabs of fabric."""
    parts, z = [], 0.0
    for _ in range(int(rng.integers(2, 6))):
        w, d, h = _u(rng, 0.25, 0.6) * scale, _u(rng, 0.2, 0.5) * scale, _u(rng, 0.02, 0.07)
        x, y = _u(rng, -0.12, 0.12) * scale, _u(rng, -0.1, 0.1) * scale
        parts.append(box_part(x - w / 2, x + w / 2, y - d / 2, y + d / 2, z, z + h, pick_color(rng, "fabric")))
        z += h * _u(rng, 0.5, 1.0)
    return _item(parts)


def junk_box(rng: Rng, scale: float = 1.0) -> Template:
    """An open carton with odds and ends sticking out over its rim."""
    c = pick_color(rng, "paper")
    w, d, h, t = _u(rng, 0.3, 0.6) * scale, _u(rng, 0.25, 0.45) * scale, _u(rng, 0.2, 0.4) * scale, 0.01
    parts = [box_part(-w / 2, w / 2, -d / 2, d / 2, 0, t, c),
             box_part(-w / 2, -w / 2 + t, -d / 2, d / 2, t, h, c), box_part(w / 2 - t, w / 2, -d / 2, d / 2, t, h, c),
             box_part(-w / 2 + t, w / 2 - t, -d / 2, -d / 2 + t, t, h, c),
             box_part(-w / 2 + t, w / 2 - t, d / 2 - t, d / 2, t, h, c)]
    for _ in range(int(rng.integers(2, 5))):
        sw, sd = _u(rng, 0.05, 0.4) * (w - 2 * t), _u(rng, 0.05, 0.4) * (d - 2 * t)
        x = _u(rng, -w / 2 + t + sw / 2, w / 2 - t - sw / 2)
        y = _u(rng, -d / 2 + t + sd / 2, d / 2 - t - sd / 2)
        top = h + _u(rng, -0.05, 0.15) * scale
        parts.append(box_part(x - sw / 2, x + sw / 2, y - sd / 2, y + sd / 2, t, top,
                              pick_color(rng, ("plastic", "metal", "paper")[int(rng.integers(3))])))
    return _item(parts)


def cable(rng: Rng, scale: float = 1.0) -> Template:
    """A cable lying in a zigzag: alternating runs along x and y, thick enough to be scanned."""
    c = pick_color(rng, ("plastic", "metal")[int(rng.integers(2))])
    t = _u(rng, 0.012, 0.025)
    x, y, parts = 0.0, 0.0, []
    for k in range(int(rng.integers(3, 7))):
        run = _u(rng, 0.15, 0.6) * scale * (1 if rng.random() < 0.5 else -1)
        if k % 2 == 0:
            parts.append(box_part(min(x, x + run) - t / 2, max(x, x + run) + t / 2, y - t / 2, y + t / 2, 0, t, c,
                                  density=4.0))
            x += run
        else:
            parts.append(box_part(x - t / 2, x + t / 2, min(y, y + run) - t / 2, max(y, y + run) + t / 2, 0, t, c,
                                  density=4.0))
            y += run
    return _item(parts)


def shoes(rng: Rng, scale: float = 1.0) -> Template:
    """A pair of shoes side by side: sole plus upper each."""
    c = pick_color(rng, ("fabric", "metal", "wood")[int(rng.integers(3))])
    w, length, h, gap = _u(rng, 0.08, 0.11), _u(rng, 0.24, 0.31), _u(rng, 0.07, 0.14), _u(rng, 0.01, 0.08)
    parts = []
    for side in (-1, 1):
        x = side * (gap + w) / 2
        parts.append(box_part(x - w / 2, x + w / 2, -length / 2, length / 2, 0, 0.025, c))
        parts.append(box_part(x - w / 2, x + w / 2, -length / 2, length / 2 - length * 0.4, 0.025, h, c))
    return _item(parts)


def bare_plant(rng: Rng, scale: float = 1.0) -> Template:
    """Foliage without a pot (a plant in a bag, a bunch of branches): a few leafy blocks."""
    parts, z = [], 0.0
    for _ in range(int(rng.integers(2, 4))):
        w, h = _u(rng, 0.2, 0.5) * scale, _u(rng, 0.2, 0.45) * scale
        x, y = _u(rng, -0.08, 0.08), _u(rng, -0.08, 0.08)
        parts.append(box_part(x - w / 2, x + w / 2, y - w / 2, y + w / 2, z, z + h, pick_color(rng, "leaf"), density=0.7))
        z += h * _u(rng, 0.6, 0.9)
    return _item(parts)


def paper_pile(rng: Rng, scale: float = 1.0) -> Template:
    """Loose papers and magazines: thin sheets stacked with offsets."""
    parts, z = [], 0.0
    for _ in range(int(rng.integers(2, 6))):
        w, d, h = _u(rng, 0.2, 0.32), _u(rng, 0.15, 0.24), _u(rng, 0.004, 0.02)
        x, y = _u(rng, -0.05, 0.05), _u(rng, -0.05, 0.05)
        parts.append(box_part(x - w / 2, x + w / 2, y - d / 2, y + d / 2, z, z + h, pick_color(rng, "paper")))
        z += h
    return _item(parts)


ClutterBuilder = Callable[..., Template]
ON_FLOOR: tuple[ClutterBuilder, ...] = (bag, clothes, junk_box, cable, shoes, bare_plant)
ON_FURNITURE: tuple[ClutterBuilder, ...] = (paper_pile, clothes, bag, junk_box, cable)
SURFACE_SCALE = 0.6  # clutter on a table or shelf is smaller than on the floor


def floor_item(rng: Rng) -> Template:
    return ON_FLOOR[int(rng.integers(len(ON_FLOOR)))](rng)


def surface_item(rng: Rng) -> Template:
    return ON_FURNITURE[int(rng.integers(len(ON_FURNITURE)))](rng, SURFACE_SCALE)
