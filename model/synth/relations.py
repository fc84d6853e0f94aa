"""Ground-truth relationships, each decided by one small geometric rule on the objects' boxes.

Rules (tolerances in metres; see README.md for the same table):

============ ================================================================================
predicate    rule (subject ``a``, object ``b``)
============ ================================================================================
standing on  ``rests_on(a, b)``, ``a`` upright (height >= LYING_RATIO x its longer horizontal
             side) and not ``covered_by(a, b)``
lying on     ``rests_on(a, b)``, ``a`` flat (height < LYING_RATIO x longer side), not covered
standing in  ``rests_on(a, b)``, upright, and ``covered_by(a, b)`` (a part of ``b`` above it:
             a book in a bookshelf compartment)
lying in     ``rests_on(a, b)``, flat and covered
attached to  ``b`` is a wall and ``a``'s box penetrates ``b``'s box by >= EMBED_MIN (doors and
             windows are set into the wall)
hanging on   ``b`` is a wall, ``a`` does not penetrate it, ``a``'s box is within WALL_CONTACT of
             the wall's box, and ``a``'s bottom is above the floor top + FLOOR_TOL (pictures,
             mirrors, clocks, curtains)
close by     both stand on the floor and their footprints are at most ``close_by_distance``
             apart; chosen as each piece's nearest neighbour, subject = the smaller id
bigger than  ``a`` and ``b`` are a close-by pair and vol(a) >= ``bigger_ratio`` x vol(b)
front        ``a`` and ``b`` are a close-by pair, ``b`` has a front (chairs, sofas, desks, beds,
             ...; box +y) and ``a``'s centre lies in front of ``b``: beyond its front face and
             within its width (a coffee table before a sofa, a chair at a desk)
============ ================================================================================

``rests_on(a, b)``: ``a``'s bottom is within REST_TOL of the top of one of ``b``'s parts and
``a``'s footprint centre lies on that part's footprint.

Every non-structural object gets exactly one support relation (to the object it was placed
on); close-by and bigger-than edges are added while the subject has fewer than
``max_relations_per_subject`` edges. The list is sorted by (subject, object, predicate id).

The rules themselves live in :mod:`graphwrit3r.model.grounding.predicates`, which grounding
at inference uses too. ``SynthConfig.relation_set`` picks the predicates written: ``"v2"`` (the
default, the nine above) or ``"3dssg"``, which adds every other predicate the boxes decide:
*supported by* beside each support edge and *inside* beside each *standing/lying in* (both
uncapped, they restate the support), then for close-by pairs *smaller than* (the reverse of
bigger than), *higher than* / *lower than* (tops at least HEIGHT_MIN apart) and *behind* /
*left* / *right* of an object with a front (in its own frame, like *front*), while the subject
has fewer than ``max_relations_per_subject`` edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graphwrit3r.model.geometry.box import Box, footprint_gap
from graphwrit3r.model.grounding.predicates import (
    EMBED_MIN,
    FLOOR_TOL,
    LYING_RATIO,
    REST_TOL,
    WALL_CONTACT,
    covered_by,
    is_bigger,
    is_higher,
    is_in_front,
    is_upright,
    rests_on,
    side_of,
    support_predicate,
    wall_predicate,
)
from graphwrit3r.schemas.vocab import predicates_3dssg

from .config import SynthConfig
from .parts import Kind
from .world import WorldObject

__all__ = [
    "EMBED_MIN", "FLOOR_TOL", "LYING_RATIO", "REST_TOL", "WALL_CONTACT", "Edge", "covered_by", "is_bigger",
    "is_in_front", "is_upright", "rests_on", "scene_relationships", "support_predicate",
    "wall_predicate",
]


@dataclass(frozen=True)
class Edge:
    subject: int
    predicate: str
    object: int


def _xy_bounds(boxes: list[Box]) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(c.min(axis=0), c.max(axis=0)) for c in (b.corners_xy() for b in boxes)]


def scene_relationships(objects: list[WorldObject], cfg: SynthConfig) -> list[Edge]:
    """All ground-truth edges of a scene whose objects are already in canonical order."""
    floor_top = next((o.box.top for o in objects if o.kind == Kind.FLOOR), 0.0)
    edges: list[Edge] = []
    per_subject: dict[int, int] = {}

    def add(s: int, predicate: str, o: int) -> None:
        edges.append(Edge(s, predicate, o))
        per_subject[s] = per_subject.get(s, 0) + 1

    for i, obj in enumerate(objects):
        if obj.parent is None:
            continue
        parent = objects[obj.parent]
        if obj.kind == Kind.WALL_ITEM:
            predicate = wall_predicate(obj.box, parent.box, floor_top)
        else:
            predicate = support_predicate(obj.box, parent.parts)
        if predicate is not None:
            add(i, predicate, obj.parent)

    furniture = [i for i, o in enumerate(objects) if o.kind == Kind.FURNITURE]
    close_pairs: list[tuple[int, int]] = []
    reach = _xy_bounds([objects[i].box for i in furniture])
    for k, i in enumerate(furniture):
        # boxes whose xy bounds are farther apart than the threshold cannot be close by
        lo, hi = reach[k]
        near = [j for m, j in enumerate(furniture) if j != i and
                (np.maximum(reach[m][0] - hi, lo - reach[m][1]).max() <= cfg.close_by_distance)]
        if not near:
            continue
        gap, j = min((footprint_gap(objects[i].box, objects[j].box), j) for j in near)
        pair = (min(i, j), max(i, j))
        if gap <= cfg.close_by_distance and pair not in close_pairs and \
                per_subject.get(pair[0], 0) < cfg.max_relations_per_subject:
            close_pairs.append(pair)
            add(pair[0], "close by", pair[1])
    for s, o in close_pairs:
        for big, small in ((s, o), (o, s)):
            if is_bigger(objects[big].box, objects[small].box, cfg.bigger_ratio) and \
                    per_subject.get(big, 0) < cfg.max_relations_per_subject:
                add(big, "bigger than", small)
    for s, o in close_pairs:
        for viewer, other in ((s, o), (o, s)):
            if objects[viewer].has_front and is_in_front(objects[other].box, objects[viewer].box) and \
                    per_subject.get(other, 0) < cfg.max_relations_per_subject:
                add(other, "front", viewer)
    if cfg.relation_set == "3dssg":
        _add_3dssg_edges(objects, edges, close_pairs, cfg, add, per_subject)
    predicate_id = {name: k for k, name in enumerate(predicates_3dssg())}
    return sorted(edges, key=lambda e: (e.subject, e.object, predicate_id[e.predicate]))


def _add_3dssg_edges(objects: list[WorldObject], edges: list[Edge], close_pairs: list[tuple[int, int]],
                     cfg: SynthConfig, add, per_subject: dict[int, int]) -> None:
    """The predicates of the ``"3dssg"`` relation set beyond the nine of ``"v2"`` (see the module doc)."""
    for e in list(edges):
        if e.predicate in ("standing on", "lying on", "standing in", "lying in"):
            edges.append(Edge(e.subject, "supported by", e.object))
            if e.predicate.endswith(" in"):
                edges.append(Edge(e.subject, "inside", e.object))

    def room_for(subject: int) -> bool:
        return per_subject.get(subject, 0) < cfg.max_relations_per_subject

    for s, o in close_pairs:
        for big, small in ((s, o), (o, s)):
            if is_bigger(objects[big].box, objects[small].box, cfg.bigger_ratio) and room_for(small):
                add(small, "smaller than", big)
        for high, low in ((s, o), (o, s)):
            if is_higher(objects[high].box, objects[low].box):
                if room_for(high):
                    add(high, "higher than", low)
                if room_for(low):
                    add(low, "lower than", high)
        for viewer, other in ((s, o), (o, s)):
            side = side_of(objects[other].box, objects[viewer].box) if objects[viewer].has_front else None
            if side in ("behind", "left", "right") and room_for(other):
                add(other, side, viewer)
