"""Request and response models for open-vocabulary scene-graph queries (issue #8).

Shared by the Python engine (``graphwrit3r.model.query.QueryEngine``), the HTTP routes
``POST /v1/scene-graphs/{id}/query`` and ``POST /v1/search``, and the clients.

A query is either plain ``text`` ("everything on the shelf"), parsed by the engine into a
subject / predicate / object pattern, or a structured ``pattern``; either may be combined
with, or replaced by, spatial filters (``within`` a sphere, ``inside`` an axis-aligned box).
Every returned element carries a score in [-1, 1] (cosine similarity of sentence
embeddings) and ``why``: which slot matched which graph string, with what similarity.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .graph import LABEL_MAX_CHARS, Finite, Positive, Relationship, SceneObject, Vec3

QUERY_TEXT_MAX_CHARS = 512
WILDCARD = "*"
TOP_K_MAX = 1000
SEARCH_GRAPH_IDS_MAX = 10_000


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class Pattern(_Strict):
    """A triplet pattern; ``"*"`` matches anything. Phrases are matched by meaning, not spelling."""

    subject: str = Field(default=WILDCARD, min_length=1, max_length=LABEL_MAX_CHARS)
    predicate: str = Field(default=WILDCARD, min_length=1, max_length=LABEL_MAX_CHARS)
    object: str = Field(default=WILDCARD, min_length=1, max_length=LABEL_MAX_CHARS)

    @model_validator(mode="after")
    def _not_blank(self) -> Pattern:
        for name in ("subject", "predicate", "object"):
            if not getattr(self, name).strip():
                raise ValueError(f"pattern.{name} must not be blank (use '*' for any)")
        return self


class Sphere(_Strict):
    """Keep objects whose box centre lies within ``radius`` metres of ``center``."""

    center: Vec3
    radius: Positive


class Box(_Strict):
    """Keep objects whose box centre lies inside this axis-aligned box (bounds inclusive)."""

    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> Box:
        if any(lo > hi for lo, hi in zip(self.min, self.max, strict=True)):
            raise ValueError("inside.min must be <= inside.max on every axis")
        return self


class QueryRequest(_Strict):
    """One query against one graph. Give ``text`` or ``pattern`` (not both), and/or a spatial filter.

    ``threshold`` (None = the engine's calibrated per-slot defaults) is the minimum cosine
    similarity every specified slot must reach; an element's score is the mean over its slots.
    """

    text: str | None = Field(default=None, min_length=1, max_length=QUERY_TEXT_MAX_CHARS)
    pattern: Pattern | None = None
    within: Sphere | None = None
    inside: Box | None = None
    top_k: int = Field(
        default=20, ge=1, le=TOP_K_MAX, description="Most objects and most relationships returned."
    )
    threshold: Finite | None = Field(default=None, ge=-1.0, le=1.0)
    min_evidence: Finite | None = Field(
        default=None, ge=0.0, le=1.0,
        description="Only objects whose grounding evidence is at least this (objects without a score never match).",
    )
    max_evidence: Finite | None = Field(
        default=None, ge=0.0, le=1.0,
        description="Only objects whose grounding evidence is at most this: the ones the scan barely backs.",
    )

    @property
    def evidence_bounds(self) -> tuple[float, float] | None:
        """(low, high) when an evidence bound is given, else None."""
        if self.min_evidence is None and self.max_evidence is None:
            return None
        return (self.min_evidence or 0.0, 1.0 if self.max_evidence is None else self.max_evidence)

    @model_validator(mode="after")
    def _one_query(self) -> QueryRequest:
        if self.text is not None and self.pattern is not None:
            raise ValueError("give either text or pattern, not both")
        if self.text is not None and not self.text.strip():
            raise ValueError("text must not be blank")
        filters = (self.within, self.inside, self.evidence_bounds)
        if self.text is None and self.pattern is None and all(f is None for f in filters):
            raise ValueError("give text, pattern, within, inside, min_evidence or max_evidence")
        bounds = self.evidence_bounds
        if bounds is not None and bounds[0] > bounds[1]:
            raise ValueError("min_evidence must be <= max_evidence")
        return self


class SearchRequest(QueryRequest):
    """The same query run over many stored graphs; ``top_k`` applies per graph."""

    graph_ids: list[str] | None = Field(
        default=None, max_length=SEARCH_GRAPH_IDS_MAX, description="Only search these graphs (None = all)."
    )
    max_graphs: int = Field(default=20, ge=1, le=TOP_K_MAX, description="Most graphs returned.")


Slot = Literal["subject", "predicate", "object", "label", "triplet", "within", "inside", "evidence"]


class SlotMatch(_Strict):
    """Why an element matched: query phrase ``query`` (via ``via``, a lexicon expansion) ~ graph string ``matched``."""

    slot: Slot
    query: str
    matched: str
    similarity: float = Field(description="Cosine similarity; 1.0 for spatial slots.")
    via: str | None = Field(
        default=None, description="The lexicon phrase that matched best, if not the query itself."
    )
    distance: float | None = Field(default=None, description="Metres from the sphere centre (slot 'within').")


class ObjectHit(_Strict):
    """An object to highlight; ``object`` carries the box (center, size, yaw).

    In pattern mode the object is the subject of its best-matching ``relationship``.
    """

    object: SceneObject
    score: float
    why: list[SlotMatch]
    relationship: Relationship | None = None


class RelationshipHit(_Strict):
    """A matching edge, with both end objects (and so both boxes) inlined."""

    relationship: Relationship
    subject: SceneObject
    object: SceneObject
    text: str = Field(description="The triplet as a sentence, e.g. 'book lying on shelf'.")
    score: float
    why: list[SlotMatch]


class ParsedQuery(_Strict):
    """How the engine read the query. ``None`` slots are wildcards.

    ``mode``: ``pattern`` (a predicate or object was given: relationships are matched slot by
    slot, and the answer objects are their subjects), ``label`` (only a subject: objects are
    matched by label, relationships by whole-triplet similarity to the text) or ``spatial``.
    """

    source: Literal["text", "pattern", "spatial"]
    mode: Literal["pattern", "label", "spatial"]
    subject: str | None = None
    predicate: str | None = None
    object: str | None = None
    predicate_phrases: list[str] = Field(
        default_factory=list, description="Lexicon expansion of the predicate."
    )
    text: str | None = Field(default=None, description="The phrase used for whole-triplet matching.")


class QueryResult(_Strict):
    """Ranked answers for one graph, best first."""

    graph_id: str
    parsed: ParsedQuery
    thresholds: dict[str, float] = Field(description="Per-slot minimum similarity actually applied.")
    objects: list[ObjectHit] = Field(default_factory=list)
    relationships: list[RelationshipHit] = Field(default_factory=list)
    total_objects: int = Field(ge=0, description="Objects that matched before top_k.")
    total_relationships: int = Field(ge=0, description="Relationships that matched before top_k.")


class GraphHit(_Strict):
    """One graph that matched, with its best elements; ``score`` is its best element's score."""

    graph_id: str
    score: float
    objects: list[ObjectHit] = Field(default_factory=list)
    relationships: list[RelationshipHit] = Field(default_factory=list)


class SearchResult(_Strict):
    """Graphs ranked by their best match, best first."""

    parsed: ParsedQuery
    thresholds: dict[str, float]
    graphs: list[GraphHit] = Field(default_factory=list)
    searched: int = Field(ge=0, description="Graphs looked at.")
    matched: int = Field(ge=0, description="Graphs with at least one match, before max_graphs.")
