"""One graph from the graphs of a partition's regions.

Why each step:

* **ownership**: a region's crop reaches past its footprint (to hold its walls), so it also sees
  a strip of its neighbours through their openings; an object whose centre lies in another
  region's footprint belongs to that region, which decoded it from its whole extent, and the
  partial copy is left out (not walls, doors and windows: they stand on the borders, a door in
  its opening, so both sides decode them);
* **fusion**: objects that lie on no footprint (walls, doors in them) or in the overlap of two
  tiles are decoded by both sides; same-label boxes overlapping by more than ``merge_iou`` are
  one object, fused by the writer's own rules (:class:`~graphwrit3r.model.generation.merging.DuplicateMerger`:
  the first kept, the repeat's relationships moved to it), with each region's own objects first;
* **ids**: 0..n-1 over the merged graph, so they are unique across regions;
* **relationships across regions**: no region saw both ends, so a geometric pass over pairs
  from different regions adds what the boxes decide (a door or window set into a wall is
  *attached to* it, floor-standing objects within ``close_by_m`` are *close by*), with the rules
  the generator and grounding use (``model/grounding/predicates.py``);
* **rooms**: each region becomes a room node holding the objects whose centre lies on its
  footprint (or, off every footprint, the objects it decoded): the room -> object layer.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from graphwrit3r.model.generation.merging import DuplicateMerger
from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.grounding.predicates import FLOOR_TOL, is_close_by, wall_predicate
from graphwrit3r.schemas.graph import Relationship, Room, SceneGraph, SceneObject

from .partition import Partition

SET_INTO_WALL = frozenset({"door", "window"})
BORDER_LABELS = frozenset({"wall"}) | SET_INTO_WALL  # they stand on region borders: fused, never dropped
CLOSE_BY_M = 0.5
MAX_CROSS_EDGES_PER_OBJECT = 3


@dataclass
class MergedGraph:
    """The merged objects (ids 0..n-1), relationships and rooms, in the partition's frame."""

    objects: list[SceneObject]
    relationships: list[Relationship]
    rooms: list[Room]
    region_of_object: list[int]  # which region decoded each merged object
    dropped_foreign: int  # partial copies of objects owned by another region
    fused: int  # objects fused into one decoded by another region
    cross_edges: int  # relationships added across regions


def merge_regions(
    partition: Partition,
    graphs: Sequence[SceneGraph],
    merge_iou: float | None = 0.25,
    predicates: Sequence[str] | None = None,
    close_by_m: float = CLOSE_BY_M,
) -> MergedGraph:
    """Merge ``graphs[k]`` (decoded from region ``k``'s crop, in the partition's frame) into one."""
    if len(graphs) != len(partition.regions):
        raise ValueError(f"{len(graphs)} graphs for {len(partition.regions)} regions")
    candidates: list[tuple[int, int, int, SceneObject]] = []  # (order key, region, old id, object)
    dropped = 0
    for k, graph in enumerate(graphs):
        if not graph.objects:
            continue
        home = partition.region_of(np.array([o.center[:2] for o in graph.objects]))
        for obj, h in zip(graph.objects, home, strict=True):
            if h >= 0 and h != k and obj.label not in BORDER_LABELS:
                dropped += 1
                continue
            candidates.append((0 if h == k and obj.label not in BORDER_LABELS else 1, k, obj.id, obj))
    candidates.sort(key=lambda c: c[0])  # stable: each region's own objects first, in decode order
    merger = DuplicateMerger(merge_iou)
    provisional: dict[tuple[int, int], int] = {}
    kept: list[tuple[int, int, SceneObject]] = []  # (provisional id, region, object)
    for pid, (_, k, old, obj) in enumerate(candidates):
        provisional[(k, old)] = pid
        if merger.add(obj.model_copy(update={"id": pid})):
            kept.append((pid, k, obj))
    final = {pid: new for new, (pid, _, _) in enumerate(kept)}
    objects = [obj.model_copy(update={"id": final[pid]}) for pid, _, obj in kept]
    regions = [k for _, k, _ in kept]
    relationships: list[Relationship] = []
    for k, graph in enumerate(graphs):
        for rel in graph.relationships:
            ends = provisional.get((k, rel.subject)), provisional.get((k, rel.object))
            if ends[0] is None or ends[1] is None:
                continue  # an end was another region's object
            mapped = merger.relationship(rel.model_copy(update={"subject": ends[0], "object": ends[1]}))
            if mapped is not None:
                relationships.append(mapped.model_copy(update={"subject": final[mapped.subject], "object": final[mapped.object]}))
    cross = cross_region_relationships(objects, regions, relationships, partition.floor_z, predicates, close_by_m)
    rooms = room_layer(partition, objects, regions)
    fused = len(candidates) - len(kept)
    return MergedGraph(objects, relationships + cross, rooms, regions, dropped, fused, len(cross))


def cross_region_relationships(
    objects: list[SceneObject],
    regions: list[int],
    existing: list[Relationship],
    floor_z: float,
    predicates: Sequence[str] | None = None,
    close_by_m: float = CLOSE_BY_M,
) -> list[Relationship]:
    """Edges the boxes decide between objects decoded by different regions (no region saw both)."""
    allowed = None if predicates is None else set(predicates)
    if len(objects) < 2 or len(set(regions)) < 2:
        return []
    boxes = [Box(tuple(o.center), tuple(o.size), o.yaw) for o in objects]
    centre = np.array([o.center[:2] for o in objects])
    reach = np.array([np.hypot(o.size[0], o.size[1]) / 2 for o in objects])
    region = np.array(regions)
    linked = {(r.subject, r.object) for r in existing} | {(r.object, r.subject) for r in existing}
    per_object = np.zeros(len(objects), np.int64)
    edges: list[Relationship] = []
    floor_top = floor_z
    on_floor = np.array([b.bottom <= floor_top + FLOOR_TOL + 0.05 for b in boxes])
    for a in range(len(objects)):
        near = np.nonzero((region != region[a]) & (np.linalg.norm(centre - centre[a], axis=1) <= reach + reach[a] + close_by_m))[0]
        for b in near:
            if b <= a and objects[b].label not in SET_INTO_WALL:
                continue  # each unordered pair once, except a door/window subject
            if (a, b) in linked or max(per_object[a], per_object[b]) >= MAX_CROSS_EDGES_PER_OBJECT:
                continue
            predicate, subject, obj = _cross_predicate(objects, boxes, on_floor, a, int(b), floor_top, close_by_m)
            if predicate is None or (allowed is not None and predicate not in allowed):
                continue
            edges.append(Relationship(subject=objects[subject].id, predicate=predicate, object=objects[obj].id))
            linked |= {(subject, obj), (obj, subject)}
            per_object[[subject, obj]] += 1
    return edges


def _cross_predicate(objects, boxes, on_floor, a: int, b: int, floor_top: float, close_by_m: float):
    la, lb = objects[a].label, objects[b].label
    for s, o in ((a, b), (b, a)):
        if (objects[s].label in SET_INTO_WALL and objects[o].label == "wall"
                and wall_predicate(boxes[s], boxes[o], floor_top) == "attached to"):
            return "attached to", s, o
    if "wall" in (la, lb) or "floor" in (la, lb) or "ceiling" in (la, lb):
        return None, a, b
    if on_floor[a] and on_floor[b] and is_close_by(boxes[a], boxes[b], close_by_m):
        return "close by", min(a, b), max(a, b)
    return None, a, b


def room_layer(partition: Partition, objects: list[SceneObject], regions: list[int]) -> list[Room]:
    """One room node per region with the objects it holds (the footprint under the centre, else the decoder)."""
    home = partition.region_of(np.array([o.center[:2] for o in objects])) if objects else np.zeros(0, np.int64)
    members: list[list[int]] = [[] for _ in partition.regions]
    for obj, h, k in zip(objects, home, regions, strict=True):
        members[int(h) if h >= 0 else k].append(obj.id)
    return [
        Room(id=r.id, label=r.label, polygon=[(round(float(x), 4), round(float(y), 4)) for x, y in r.polygon], objects=members[i])
        for i, r in enumerate(partition.regions)
    ]


__all__ = ["MergedGraph", "cross_region_relationships", "merge_regions", "room_layer"]
