"""Object sizes of generator v3: real-world class means with a wide per-object spread.

v2 drew each class from one recipe whose ranges vary by 5-20 %, so a model could learn each
class's template instead of measuring the scan. v3 rescales every built template (parts and
surfaces, axis by axis about its bottom centre) to ``anchor x spread x furniture_scale``:

* the anchor is the class's mean size in real annotations where one is published, else the
  recipe's own size: the per-class mean box sizes that VoteNet (Qi et al., ICCV 2019) and
  mmdetection3d use as size priors, ``configs/votenet/votenet_8xb16_sunrgbd-3d.py`` (SUN
  RGB-D, oriented boxes: the first value is the depth along the object's heading, the second
  its width) and ``configs/votenet/votenet_8xb8_scannet-3d.py`` (ScanNet-18, axis-aligned
  boxes, so only the larger horizontal side and the height are used);
* the spread is log-uniform per axis in [1 / (1 + s), 1 + s] with ``s = size_spread``, capped per
  class on the axes that real furniture keeps near a standard (seat and table heights);
* ``furniture_scale`` is one fixed factor for the whole scene (the robustness benchmark's
  furniture x 0.8 / x 1.25 conditions).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .parts import Part, Surface, Template

# (width along the front, depth, height) in metres; None keeps the recipe's size on that axis
SIZE_ANCHORS: dict[str, tuple[float | None, float | None, float | None]] = {
    # SUN RGB-D means (VoteNet): bed, table, sofa, chair, toilet, desk, night_stand, bookshelf, bathtub
    "bed": (1.620, 2.114, 0.927),
    "table": (1.280, 0.791, 0.718),
    "sofa": (1.867, 0.924, 0.845),
    "chair": (0.553, 0.592, 0.827),
    "toilet": (0.454, 0.699, 0.756),
    "desk": (1.346, 0.695, 0.736),
    "nightstand": (0.632, 0.501, 0.683),
    "bookshelf": (1.071, 0.405, 1.689),
    "bathtub": (1.398, 0.766, 0.473),
    # ScanNet-18 means (VoteNet): larger horizontal side and height only
    "cabinet": (0.812, None, 0.926),
    "refrigerator": (0.711, None, None),  # ScanNet's 1.30 m height is the scanned part of the door
    "sink": (0.509, None, 0.301),
    "trash can": (0.492, None, 0.580),
}

# per-axis caps on the spread (fraction): furniture people sit at keeps its height near a standard
SPREAD_CAPS: dict[str, tuple[float, float, float]] = {
    "chair": (1.0, 1.0, 0.12),
    "armchair": (1.0, 1.0, 0.12),
    "sofa": (1.0, 1.0, 0.12),
    "stool": (1.0, 1.0, 0.15),
    "table": (1.0, 1.0, 0.08),
    "desk": (1.0, 1.0, 0.08),
    "counter": (1.0, 0.15, 0.06),
    "toilet": (0.2, 0.2, 0.1),
    "bed": (1.0, 0.15, 1.0),  # beds come in widths; lengths stay near 2 m
}


def resized(template: Template, factors: tuple[float, float, float]) -> Template:
    """``template`` with every part and surface scaled by ``factors`` about its bottom centre."""
    f = np.asarray(factors, np.float64)
    if np.all(f == 1.0):
        return template
    parts = tuple(Part(tuple(float(v) for v in np.asarray(p.center) * f), tuple(float(v) for v in np.asarray(p.size) * f),
                       p.color, p.density, p.faces) for p in template.parts)
    surfaces = tuple(Surface(s.x0 * f[0], s.x1 * f[0], s.y0 * f[1], s.y1 * f[1], s.z * f[2], s.clearance * f[2],
                             s.accepts) for s in template.surfaces)
    return replace(template, parts=parts, surfaces=surfaces)


def spread_factors(rng: np.random.Generator, label: str, spread: float) -> np.ndarray:
    """Per-axis log-uniform factors in [1 / (1 + s), 1 + s], ``s`` capped per class and axis."""
    caps = np.minimum(spread, np.asarray(SPREAD_CAPS.get(label, (1.0, 1.0, 1.0))))
    return np.exp(rng.uniform(-1.0, 1.0, 3) * np.log1p(caps))


def size_factors(rng: np.random.Generator, template: Template, spread: float, scale: float) -> tuple[float, ...]:
    """Factors that take ``template`` to its class anchor x a random spread x ``scale``.

    With ``spread`` 0 the recipe is kept as it is and only ``scale`` applies (and nothing is
    drawn), so ``furniture_scale`` alone turns a v2 room's furniture by exactly that factor.
    """
    if spread <= 0:
        return (scale, scale, scale)
    anchor = SIZE_ANCHORS.get(template.label, (None, None, None))
    to_anchor = [1.0 if a is None or s <= 0 else a / s for a, s in zip(anchor, template.size, strict=True)]
    factors = np.asarray(to_anchor) * spread_factors(rng, template.label, spread) * scale
    return tuple(float(v) for v in factors)
