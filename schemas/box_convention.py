"""What a box in a scene graph measures, so ground truth, the decoder, evaluation and exports agree.

Two conventions exist, and a graph's boxes follow one of them:

``observed`` (the convention of real annotations such as ScanNet and 3RScan/3DSSG, and of generator v4):
    an object's box is the tight box, at the object's yaw, of the scan samples that belong to it: what
    was seen, not how the object was built. A wall, floor or ceiling is a thin box on its visible
    surface; an open door's box holds its leaf; a bed's box stops where the scan stops seeing it. No
    extent is thinner than :data:`MIN_BOX_EXTENT_M`: a flat surface is grown symmetrically about its
    samples, so a wall is a slab centred on its visible face. An object seen by fewer than
    :data:`MIN_OBSERVED_SAMPLES` samples keeps its built box (nothing else could say where it is).

``construction`` (generators v2 and v3, kept so their scenes stay reproducible):
    the box of the parts the generator built: walls are 10 cm slabs behind the visible face, floors
    5 cm slabs below it, doors closed and flush.
"""

from __future__ import annotations

from typing import Literal

BoxConvention = Literal["observed", "construction"]
BOX_CONVENTIONS: tuple[BoxConvention, ...] = ("observed", "construction")
MIN_BOX_EXTENT_M = 0.05  # two coordinate bins: a flat surface's box is never thinner
MIN_OBSERVED_SAMPLES = 8

__all__ = ["BOX_CONVENTIONS", "MIN_BOX_EXTENT_M", "MIN_OBSERVED_SAMPLES", "BoxConvention"]
