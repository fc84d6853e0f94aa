"""Every 3DSSG predicate that geometry can decide, as one rule on two oriented boxes.

One module for the generator's ground truth (``model/synth/relations.py`` decides its edges
with the ``is_*`` / ``*_predicate`` rules) and for grounding at inference (:func:`consistency`
scores a decoded edge with the same rules), so the two can never disagree.

Rules (subject ``a``, object ``b``; tolerances in metres):

=============== ===========================================================================
predicate       rule
=============== ===========================================================================
standing on     ``rests_on(a, b)``, ``a`` upright (height >= LYING_RATIO x its longer
                horizontal side), not ``covered_by(a, b)``
lying on        ``rests_on``, ``a`` flat, not covered
standing in     ``rests_on``, upright, covered (a part of ``b`` above ``a``: a book in a shelf)
lying in        ``rests_on``, flat, covered
supported by    ``rests_on`` in any pose (3DSSG's generic support)
inside          ``a``'s box lies in ``b``'s box (at least INSIDE_SHARE of ``a``'s footprint
                area inside ``b``'s footprint and ``a``'s z-range within ``b``'s)
hanging in      inside, and ``a``'s bottom is more than FLOOR_TOL above ``b``'s bottom
attached to     ``a``'s box penetrates ``b``'s (a wall) by >= EMBED_MIN (doors, windows)
hanging on      ``a`` within WALL_CONTACT of ``b`` without penetrating it, its bottom above the
                floor's top + FLOOR_TOL (pictures, mirrors, curtains)
close by        footprints at most ``close_by_distance`` apart
bigger than     vol(a) >= ``bigger_ratio`` x vol(b); smaller than: the reverse
higher than     ``a``'s top lies at least HEIGHT_MIN above ``b``'s top; lower than: the reverse
front, behind,  the sector of ``b``'s own frame that holds ``a``'s centre (see below)
left, right
=============== ===========================================================================

**Viewpoint of front / behind / left / right.** They are judged in the object ``b``'s own
frame, not from a camera: an object with a front faces its box's +y axis (the schema's box
convention), so ``a`` is *front* of ``b`` when ``a``'s centre lies beyond ``b``'s +y face and
within its width, *behind* beyond its -y face, *right* beyond its +x face within its depth
and *left* beyond its -x face (seen by someone standing at ``b`` looking out of its front:
+x is their right hand). A camera-free frame makes the answer a function of the two boxes,
the same for every scan of the room. The generator writes these only for objects that have
a front.

**Predicates geometry cannot judge** (:data:`UNJUDGED`): ``none``, ``same symmetry as``,
``same as``, ``connected to``, ``part of``, ``belonging to``, ``build in``, ``cover`` and
``leaning against`` (a box carries no tilt). :func:`consistency` returns ``None`` for them,
and for any predicate outside the 3DSSG list.
"""

from __future__ import annotations

import math

import numpy as np

from graphwrit3r.model.geometry.box import Box, box_overlap_depth, footprint_gap

REST_TOL = 0.01
LYING_RATIO = 0.3
EMBED_MIN = 0.005
WALL_CONTACT = 0.1
FLOOR_TOL = 0.01
COVER_TOL = 0.005
INSIDE_SHARE = 0.9
HEIGHT_MIN = 0.2
CLOSE_BY_DISTANCE = 0.5  # the generator's default (``SynthConfig.close_by_distance``)
BIGGER_RATIO = 2.0  # the generator's default (``SynthConfig.bigger_ratio``)

# how fast a graded score falls off beyond a rule's tolerance (metres, or ratio for volumes)
DISTANCE_SCALE = 0.1
LOWER_SURFACE_SCORE = 0.75  # ``a`` rests inside ``b``'s height: on a lower part of ``b`` (a mattress below a headboard)
WRONG_POSE_SCORE = 0.3  # the support holds but ``a``'s box has the other pose (standing vs lying)

SUPPORT_PREDICATES = ("standing on", "lying on", "standing in", "lying in")
SIDE_PREDICATES = ("front", "behind", "left", "right")
UNJUDGED = frozenset(
    {"none", "same symmetry as", "same as", "connected to", "part of", "belonging to", "build in", "cover", "leaning against"}
)
JUDGED = frozenset(
    {
        *SUPPORT_PREDICATES,
        *SIDE_PREDICATES,
        "supported by",
        "inside",
        "hanging in",
        "attached to",
        "hanging on",
        "close by",
        "bigger than",
        "smaller than",
        "higher than",
        "lower than",
    }
)


def is_upright(a: Box) -> bool:
    return a.size[2] >= LYING_RATIO * max(a.size[0], a.size[1])


def rests_on(a: Box, b_parts: tuple[Box, ...]) -> bool:
    """``a``'s bottom touches the top of a part of ``b`` right under ``a``'s centre."""
    centre = np.asarray(a.center[:2])[None]
    return any(abs(a.bottom - p.top) <= REST_TOL and bool(p.contains_xy(centre, 1e-6)[0]) for p in b_parts)


def covered_by(a: Box, b_parts: tuple[Box, ...]) -> bool:
    """Some part of ``b`` lies above ``a`` (above its top) over ``a``'s centre: ``a`` is *in* ``b``."""
    centre = np.asarray(a.center[:2])[None]
    return any(p.bottom >= a.top - COVER_TOL and bool(p.contains_xy(centre)[0]) for p in b_parts)


def support_predicate(a: Box, b_parts: tuple[Box, ...]) -> str | None:
    """standing on / lying on / standing in / lying in, or None when ``a`` does not rest on ``b``."""
    if not rests_on(a, b_parts):
        return None
    pose = "standing" if is_upright(a) else "lying"
    return f"{pose} {'in' if covered_by(a, b_parts) else 'on'}"


def wall_predicate(a: Box, wall: Box, floor_top: float) -> str | None:
    """attached to (set into the wall) / hanging on (against it, off the floor), else None."""
    depth = box_overlap_depth(a, wall)
    if depth >= EMBED_MIN:
        return "attached to"
    if -WALL_CONTACT <= depth < EMBED_MIN and a.bottom > floor_top + FLOOR_TOL:
        return "hanging on"
    return None


def is_close_by(a: Box, b: Box, distance: float = CLOSE_BY_DISTANCE) -> bool:
    return footprint_gap(a, b) <= distance


def is_bigger(a: Box, b: Box, ratio: float = BIGGER_RATIO) -> bool:
    return a.volume >= ratio * b.volume


def is_smaller(a: Box, b: Box, ratio: float = BIGGER_RATIO) -> bool:
    return is_bigger(b, a, ratio)


def is_higher(a: Box, b: Box) -> bool:
    """``a`` reaches at least HEIGHT_MIN higher than ``b`` (a shelf beside a table)."""
    return a.top >= b.top + HEIGHT_MIN


def is_lower(a: Box, b: Box) -> bool:
    return is_higher(b, a)


def side_of(a: Box, b: Box) -> str | None:
    """front / behind / right / left: the sector of ``b``'s own frame holding ``a``'s centre (None: a corner or inside)."""
    x, y = b.to_local_xy(np.asarray(a.center[:2]))[0]
    hx, hy = b.size[0] / 2, b.size[1] / 2
    if abs(x) <= hx:
        return "front" if y > hy else "behind" if y < -hy else None
    if abs(y) <= hy:
        return "right" if x > hx else "left"
    return None


def is_in_front(a: Box, b: Box) -> bool:
    """``a``'s centre is beyond ``b``'s front face (+y) and within ``b``'s width."""
    return side_of(a, b) == "front"


def inside_share(a: Box, b: Box) -> float:
    """Share of ``a``'s volume inside ``b`` (exact for boxes whose yaws differ by a multiple of pi/2)."""
    local = b.to_local_xy(a.corners_xy())
    hx, hy = b.size[0] / 2, b.size[1] / 2
    ox = max(0.0, min(local[:, 0].max(), hx) - max(local[:, 0].min(), -hx))
    oy = max(0.0, min(local[:, 1].max(), hy) - max(local[:, 1].min(), -hy))
    oz = max(0.0, min(a.top, b.top) - max(a.bottom, b.bottom))
    span = np.ptp(local, axis=0)
    volume = float(span[0] * span[1] * a.size[2])
    return float(ox * oy * oz / volume) if volume > 0 else 0.0


def is_inside(a: Box, b: Box) -> bool:
    return inside_share(a, b) >= INSIDE_SHARE


def is_hanging_in(a: Box, b: Box) -> bool:
    """Inside ``b`` without standing on its bottom (clothes in a wardrobe)."""
    return is_inside(a, b) and a.bottom > b.bottom + FLOOR_TOL


# --- graded scores from the boxes alone (grounding) ------------------------------------------


def _falloff(excess: float, scale: float = DISTANCE_SCALE) -> float:
    """1 within tolerance (excess <= 0), then exp(-excess / scale)."""
    return 1.0 if excess <= 0 else math.exp(-excess / scale)


def _centre_outside(a: Box, b: Box) -> float:
    """How far ``a``'s footprint centre lies outside ``b``'s footprint (0 when on it)."""
    x, y = b.to_local_xy(np.asarray(a.center[:2]))[0]
    return float(math.hypot(max(abs(x) - b.size[0] / 2, 0.0), max(abs(y) - b.size[1] / 2, 0.0)))


def rest_score(a: Box, b: Box) -> float:
    """How well ``a`` rests on ``b`` when only ``b``'s outer box is known.

    1 when ``a``'s bottom is on ``b``'s top over ``b``'s footprint; LOWER_SURFACE_SCORE when the
    bottom lies within ``b``'s height (a lower part of ``b`` may carry it: a shelf board, a seat);
    falling off with the vertical and horizontal miss otherwise.
    """
    over = _falloff(_centre_outside(a, b))
    miss = abs(a.bottom - b.top) - REST_TOL
    vertical = _falloff(miss)
    if vertical < 1.0 and b.bottom - REST_TOL <= a.bottom <= b.top:
        vertical = max(vertical, LOWER_SURFACE_SCORE)
    return vertical * over


def _support_score(predicate: str, a: Box, b: Box) -> float:
    pose, relation = predicate.split()
    pose_ok = (pose == "standing") == is_upright(a)
    if relation == "on":
        score = rest_score(a, b)
    else:  # in: inside b, resting on something of it
        score = max(inside_share(a, b), 0.0) if a.bottom >= b.bottom - REST_TOL else 0.0
    return score * (1.0 if pose_ok else WRONG_POSE_SCORE)


def _side_score(predicate: str, a: Box, b: Box) -> float:
    """1 when ``a``'s centre lies in the predicate's sector of ``b``, falling off with the distance to it."""
    x, y = b.to_local_xy(np.asarray(a.center[:2]))[0]
    hx, hy = b.size[0] / 2, b.size[1] / 2
    along, across, half_along, half_across = {
        "front": (y, x, hy, hx),
        "behind": (-y, x, hy, hx),
        "right": (x, y, hx, hy),
        "left": (-x, y, hx, hy),
    }[predicate]
    miss = math.hypot(max(half_along - along, 0.0), max(abs(across) - half_across, 0.0))
    return _falloff(miss, 2.5 * DISTANCE_SCALE)


def _ratio_score(big: float, small: float, ratio: float) -> float:
    """0 at equal volumes, 1 from ``ratio`` up (linear in between)."""
    if small <= 0:
        return 1.0
    return float(min(max((big / small - 1.0) / (ratio - 1.0), 0.0), 1.0))


def consistency(
    predicate: str,
    a: Box,
    b: Box,
    floor_top: float | None = None,
    close_by_distance: float = CLOSE_BY_DISTANCE,
    bigger_ratio: float = BIGGER_RATIO,
) -> float | None:
    """How well the boxes bear out ``a --predicate--> b``, in [0, 1]; None where geometry cannot judge.

    Same rules as the generator, graded so a near miss scores near 1 and a clear violation near 0;
    ``floor_top`` (the floor's top, else ``b``'s bottom) is what *hanging on* must clear.
    """
    key = " ".join(predicate.lower().split())
    if key not in JUDGED:
        return None
    if key in SUPPORT_PREDICATES:
        return _support_score(key, a, b)
    if key == "supported by":
        return rest_score(a, b) if a.bottom > b.bottom + REST_TOL else inside_share(a, b)
    if key in SIDE_PREDICATES:
        return _side_score(key, a, b)
    if key == "inside":
        return inside_share(a, b)
    if key == "hanging in":
        return inside_share(a, b) * (1.0 if a.bottom > b.bottom + FLOOR_TOL else WRONG_POSE_SCORE)
    if key == "close by":
        return _falloff(footprint_gap(a, b) - close_by_distance, 2.5 * DISTANCE_SCALE)
    if key in ("bigger than", "smaller than"):
        big, small = (a, b) if key == "bigger than" else (b, a)
        return _ratio_score(big.volume, small.volume, bigger_ratio)
    if key in ("higher than", "lower than"):
        high, low = (a, b) if key == "higher than" else (b, a)
        return _falloff(low.top + HEIGHT_MIN - high.top, DISTANCE_SCALE)
    depth = box_overlap_depth(a, b)
    if key == "attached to":
        return _falloff(EMBED_MIN - depth, DISTANCE_SCALE / 2)
    # hanging on: against b (within WALL_CONTACT, not set into it) and off the floor
    floor = b.bottom if floor_top is None else floor_top
    contact = _falloff(-WALL_CONTACT - depth, DISTANCE_SCALE / 2) * _falloff(depth - EMBED_MIN, DISTANCE_SCALE / 2)
    return contact * (1.0 if a.bottom > floor + FLOOR_TOL else WRONG_POSE_SCORE)
