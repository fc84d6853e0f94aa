"""Yaw helpers of the generator; the oriented box and its measures are ``model/geometry/box.py``.

Every solid in a synthetic room is a box whose yaw is the yaw of the object it belongs to,
so one small set of box functions serves placement, relationship rules and sampling.
"""

from __future__ import annotations

import math

import numpy as np

from graphwrit3r.schemas.graph import wrap_yaw


def rotate_xy(xy: np.ndarray, yaw: float) -> np.ndarray:
    """Rotate points [N, 2] (or [2]) by ``yaw`` about the origin."""
    c, s = math.cos(yaw), math.sin(yaw)
    xy = np.asarray(xy, np.float64)
    return np.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], axis=-1)


def fold_symmetric_yaw(yaw: float, size: tuple[float, float, float], period: float) -> tuple[float, tuple]:
    """Fold a box's yaw into (-period/2, period/2] using its symmetry (period pi/2, pi or 2 pi).

    With period pi (objects without a front) the box is first turned so size[0] is its longer
    horizontal side.
    A quarter turn swaps the box's x and y extents, so the returned size is swapped to match.
    The folded yaw describes the same box, but it is a function of the geometry alone, which is
    what a model predicting boxes needs.
    """
    if abs(period - math.pi) < 1e-9 and size[0] < size[1]:  # no front: size[0] is the longer side
        yaw, size = yaw + math.pi / 2, (size[1], size[0], size[2])
    k = round(yaw / period)
    folded = yaw - k * period
    if folded <= -period / 2 + 1e-9:
        folded += period
        k -= 1
    if round(k * period / (math.pi / 2)) % 2:
        size = (size[1], size[0], size[2])
    return wrap_yaw(folded), size
