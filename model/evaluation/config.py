"""Typed settings of the scene-graph scorer; every protocol variant is an explicit switch."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from .semantic import Embedder


class MultiPredicate(StrEnum):
    """How an edge with several ground-truth predicates (3DSSG is multi-label) is counted.

    EACH: every (subject, predicate, object) ground-truth triplet is one sample (3DSSG / SGFN).
    BEST: one sample per edge, ranked by its best-ranked ground-truth predicate.
    ALL:  one sample per edge, ranked by its worst-ranked predicate (all must be in the top k).
    """

    EACH = "each"
    BEST = "best"
    ALL = "all"


@dataclass(frozen=True)
class ScoreConfig:
    """What ``score_scene`` measures and how.

    ``include_none``: when False (default, the common "relationships only" variant) only
    ground-truth edges with at least one real predicate are ranked; when True every other
    ordered pair of ground-truth objects is an extra edge whose true predicate is ``none``.
    ``max_center_distance``: centroid-distance fallback matches (ground truth that IoU
    matching left unmatched) farther than this are not made; None means no limit.
    ``temperature``: softmax temperature turning cosine similarities into class scores.
    ``max_none_edges``: with ``include_none`` a scene of n objects has n(n-1) pairs; a scene
    needing more ``none`` edges than this raises :class:`ScoringError` instead of running for minutes.
    ``embedder``: None uses the bundled offline all-MiniLM-L6-v2 (``TextEmbedder.shared()``).
    """

    object_vocabulary: tuple[str, ...] | None = None  # None: the 160 3DSSG classes
    predicate_vocabulary: tuple[str, ...] | None = None  # None: the 27 3DSSG predicates (with "none")
    iou_thresholds: tuple[float, ...] = (0.25, 0.5)
    object_ks: tuple[int, ...] = (5, 10)
    predicate_ks: tuple[int, ...] = (3, 5)
    triplet_ks: tuple[int, ...] = (50, 100)
    include_none: bool = False
    multi_predicate: MultiPredicate = MultiPredicate.EACH
    max_center_distance: float | None = 1.0
    class_aware_detection: bool = True
    temperature: float = 0.1
    max_none_edges: int = 100_000
    embedder: Embedder | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if any(not 0 < t <= 1 for t in self.iou_thresholds):
            raise ValueError("iou_thresholds must be in (0, 1]")
        for name in ("object_ks", "predicate_ks", "triplet_ks"):
            if any(k < 1 for k in getattr(self, name)):
                raise ValueError(f"{name} must be >= 1")
        if self.max_center_distance is not None and self.max_center_distance < 0:
            raise ValueError("max_center_distance must be >= 0 or None")
        if self.temperature <= 0:
            raise ValueError("temperature must be > 0")
        if self.max_none_edges < 0:
            raise ValueError("max_none_edges must be >= 0")
        object.__setattr__(self, "multi_predicate", MultiPredicate(self.multi_predicate))

    def to_dict(self) -> dict:
        """The protocol settings as JSON (written next to every summary so results are reproducible)."""
        return {
            "object_vocabulary": "3dssg160" if self.object_vocabulary is None else list(self.object_vocabulary),
            "predicate_vocabulary": "3dssg27"
            if self.predicate_vocabulary is None
            else list(self.predicate_vocabulary),
            "iou_thresholds": list(self.iou_thresholds),
            "object_ks": list(self.object_ks),
            "predicate_ks": list(self.predicate_ks),
            "triplet_ks": list(self.triplet_ks),
            "include_none": self.include_none,
            "multi_predicate": str(self.multi_predicate),
            "max_center_distance": self.max_center_distance,
            "class_aware_detection": self.class_aware_detection,
            "temperature": self.temperature,
            "max_none_edges": self.max_none_edges,
        }
