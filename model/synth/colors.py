"""Material palettes: a few plausible base colours per material, jittered per object.

Colour is a strong cue in real scans (white walls, wooden tables, fabric sofas); keeping it
plausible but varied stops a model from learning labels from colour alone.

``HELDOUT_PALETTES`` are other, equally plausible colours that the training stream never
draws: scenes generated inside ``palette_family("heldout")`` (``SynthConfig.style_family``) use
them, so a benchmark can measure generalisation to unseen styles.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

PALETTES: dict[str, tuple[tuple[float, float, float], ...]] = {
    "wall": ((0.92, 0.91, 0.88), (0.85, 0.85, 0.82), (0.90, 0.86, 0.78), (0.78, 0.82, 0.84), (0.86, 0.80, 0.76)),
    "floor": ((0.62, 0.47, 0.32), (0.55, 0.55, 0.55), (0.72, 0.64, 0.52), (0.42, 0.33, 0.26), (0.80, 0.78, 0.74)),
    "ceiling": ((0.95, 0.95, 0.94), (0.90, 0.90, 0.88)),
    "wood": ((0.55, 0.38, 0.22), (0.70, 0.55, 0.38), (0.38, 0.26, 0.16), (0.80, 0.70, 0.55), (0.92, 0.92, 0.90)),
    "metal": ((0.25, 0.25, 0.27), (0.65, 0.66, 0.68), (0.12, 0.12, 0.12)),
    "fabric": ((0.35, 0.40, 0.55), (0.55, 0.25, 0.22), (0.45, 0.45, 0.45), (0.30, 0.45, 0.35), (0.75, 0.68, 0.55)),
    "linen": ((0.95, 0.95, 0.95), (0.85, 0.88, 0.95), (0.90, 0.85, 0.80), (0.70, 0.75, 0.80)),
    "plastic": ((0.9, 0.9, 0.9), (0.15, 0.15, 0.15), (0.20, 0.45, 0.75), (0.85, 0.30, 0.25), (0.30, 0.65, 0.35)),
    "paper": ((0.80, 0.20, 0.20), (0.20, 0.35, 0.70), (0.90, 0.85, 0.60), (0.25, 0.55, 0.30), (0.95, 0.95, 0.92)),
    "ceramic": ((0.95, 0.95, 0.93), (0.80, 0.35, 0.25), (0.30, 0.50, 0.70), (0.20, 0.20, 0.22)),
    "glass": ((0.55, 0.70, 0.72), (0.35, 0.50, 0.40), (0.75, 0.80, 0.82)),
    "leaf": ((0.20, 0.45, 0.18), (0.30, 0.55, 0.25), (0.15, 0.35, 0.15)),
    "screen": ((0.05, 0.05, 0.06), (0.10, 0.10, 0.12)),
    "art": ((0.75, 0.55, 0.30), (0.30, 0.45, 0.65), (0.60, 0.30, 0.35), (0.85, 0.80, 0.65), (0.30, 0.30, 0.30)),
    "frame": ((0.95, 0.95, 0.95), (0.25, 0.20, 0.15), (0.60, 0.60, 0.60)),
}


HELDOUT_PALETTES: dict[str, tuple[tuple[float, float, float], ...]] = {
    "wall": ((0.70, 0.78, 0.70), (0.95, 0.88, 0.80), (0.62, 0.66, 0.74)),
    "floor": ((0.30, 0.30, 0.32), (0.66, 0.40, 0.30), (0.86, 0.84, 0.70)),
    "ceiling": ((0.92, 0.90, 0.84),),
    "wood": ((0.62, 0.30, 0.20), (0.45, 0.42, 0.36), (0.20, 0.18, 0.18)),
    "metal": ((0.72, 0.56, 0.30), (0.45, 0.48, 0.55)),
    "fabric": ((0.70, 0.55, 0.20), (0.50, 0.30, 0.55), (0.20, 0.55, 0.60), (0.85, 0.45, 0.45)),
    "linen": ((0.95, 0.90, 0.70), (0.80, 0.92, 0.85)),
    "plastic": ((0.95, 0.80, 0.20), (0.55, 0.30, 0.70), (0.25, 0.70, 0.70)),
    "paper": ((0.60, 0.40, 0.70), (0.95, 0.60, 0.30), (0.50, 0.50, 0.50)),
    "ceramic": ((0.30, 0.65, 0.45), (0.85, 0.75, 0.40), (0.55, 0.55, 0.60)),
    "glass": ((0.60, 0.60, 0.75), (0.50, 0.65, 0.60)),
    "leaf": ((0.35, 0.50, 0.12), (0.12, 0.42, 0.30)),
    "screen": ((0.14, 0.10, 0.10),),
    "art": ((0.20, 0.60, 0.50), (0.80, 0.40, 0.60), (0.50, 0.40, 0.20)),
    "frame": ((0.72, 0.55, 0.25), (0.10, 0.10, 0.25)),
}
FAMILIES = {"train": PALETTES, "heldout": HELDOUT_PALETTES}
_FAMILY: ContextVar[str] = ContextVar("palette_family", default="train")


@contextmanager
def palette_family(name: str) -> Iterator[None]:
    """Draw colours from the ``name`` family ("train" or "heldout") inside the block (this thread only)."""
    token = _FAMILY.set(name)
    try:
        yield
    finally:
        _FAMILY.reset(token)


def pick_color(rng: np.random.Generator, material: str, jitter: float = 0.04) -> tuple[float, float, float]:
    """One base colour of ``material`` (from the current palette family) with a small random shift, clipped to [0, 1]."""
    palette = FAMILIES[_FAMILY.get()][material]
    base = np.asarray(palette[int(rng.integers(len(palette)))])
    return tuple(float(v) for v in np.clip(base + rng.normal(0.0, jitter, 3), 0.0, 1.0))
