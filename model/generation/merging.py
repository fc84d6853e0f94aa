"""Merging repeated detections: a decoder that writes the same object twice gets one object.

Why: a small decoder falls back on its prior where it cannot read the scan, and then writes
one desk or chair several times in nearly the same place (an early bundled model wrote "desk" 53
times for 9 real desks on the test split). A repeat has the label of an earlier object and
overlaps it; real scenes almost never hold two same-label objects that overlap much (on the
synthetic test split the largest such IoU is 0.03). Merging is greedy in decode order, so the
streamed events and the final graph agree, and a merged object's relationships move to the
object it was merged into instead of being lost.

A decoder can also fall into a loop: the same label and nearly the same box again and again
until the token budget runs out (a bundled model once wrote 35 books into one real room, 14 of
them "book standing in armchair"). Merging removes the repeats from the graph but not the time
spent writing them; ``consecutive_repeats`` lets the writer end the objects section once a run
of repeats shows the decoder has stopped adding anything (``GenerateOptions.max_repeats``).
"""

from __future__ import annotations

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import box_iou
from graphwrit3r.schemas.graph import Relationship, SceneObject


class DuplicateMerger:
    """Feed objects in decode order with :meth:`add`, then map relationships with :meth:`relationship`.

    ``max_iou`` None keeps every object (relation-only mode, or a user who wants the raw output).
    """

    def __init__(self, max_iou: float | None) -> None:
        self.max_iou = max_iou
        self._kept: dict[str, list[tuple[int, Box]]] = {}
        self._merged_into: dict[int, int] = {}
        self._edges: set[tuple[int, str, int]] = set()
        self.consecutive_repeats = 0  # objects merged in a row since the last kept one

    def add(self, obj: SceneObject) -> bool:
        """True when ``obj`` is kept; False when it repeats an earlier kept object (it is merged into that one)."""
        if self.max_iou is None:
            return True
        box = Box.from_object(obj)
        same_label = self._kept.setdefault(obj.label, [])
        for kept_id, kept_box in same_label:
            if box_iou(box, kept_box) > self.max_iou:
                self._merged_into[obj.id] = kept_id
                self.consecutive_repeats += 1
                return False
        same_label.append((obj.id, box))
        self.consecutive_repeats = 0
        return True

    def runaway(self, max_repeats: int | None) -> bool:
        """Whether the last ``max_repeats`` objects all repeated earlier ones (None: never)."""
        return max_repeats is not None and self.consecutive_repeats >= max_repeats

    def relationship(self, rel: Relationship) -> Relationship | None:
        """``rel`` between kept objects, or None when merging made it a self-loop or a repeat of an earlier edge."""
        subject = self._merged_into.get(rel.subject, rel.subject)
        obj = self._merged_into.get(rel.object, rel.object)
        key = (subject, rel.predicate, obj)
        if subject == obj or key in self._edges:
            return None
        self._edges.add(key)
        if (subject, obj) == (rel.subject, rel.object):
            return rel
        return rel.model_copy(update={"subject": subject, "object": obj})

    @property
    def merged(self) -> dict[int, int]:
        """Merged object id -> the kept object id it was merged into."""
        return dict(self._merged_into)


def merge_duplicates(
    objects: list[SceneObject], relationships: list[Relationship], max_iou: float | None
) -> tuple[list[SceneObject], list[Relationship]]:
    """The whole-graph form of :class:`DuplicateMerger` (objects in decode order)."""
    merger = DuplicateMerger(max_iou)
    kept = [o for o in objects if merger.add(o)]
    edges = [r for rel in relationships if (r := merger.relationship(rel)) is not None]
    return kept, edges
