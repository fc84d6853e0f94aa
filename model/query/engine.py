"""Open-vocabulary queries over scene graphs: one graph (``query``) or many (``search``).

Three modes, chosen from the parsed query (see ``ParsedQuery``):

- ``pattern`` (a predicate or an object was given, e.g. "everything on the shelf"):
  relationships are matched slot by slot; every given slot must reach its threshold and the
  score is the mean slot similarity. The answer objects are the matching subjects.
- ``label`` (only a subject, e.g. "where is the kettle"): objects are matched by label and
  relationships by whole-triplet similarity ("kettle standing on table") to the text.
- ``spatial`` (only ``within`` / ``inside``): the objects in the region, nearest first.

Spatial filters restrict answer objects, and relationships through their subject.
``search`` runs the same matching over all graphs at once (their arrays concatenated);
in label mode it matches labels only unless ``QueryConfig.search_triplets`` is set.

Calibration (all-MiniLM-L6-v2 cosines, see tests/model/query): synonyms and plurals
score high ("couch"~"sofa" 0.86, "tv"~"television" 0.96, "chair"~"chairs" 0.82,
"chair"~"armchair" 0.73, "cup"~"mug" 0.71), near-misses lower ("sofa"~"chair" 0.61,
"tv"~"tv stand" 0.63, "shelf"~"cabinet" 0.57), unrelated 0.1-0.4. A phrase that names a
known category (see ``categories``) must reach 0.70, so "sofa" finds no chair; a free
description reaches labels at 0.60 ("seat"~"chair" 0.77, "bookcase"~"shelf" 0.61).
A compound label is a kind of its last word ("coffee table" for "table", ``kinds``) and
scores at least 0.85 there, though the embedding alone gives it 0.66.
Short prepositions embed poorly ("on"~"supported by" 0.25, "beside"~"close by" 0.41,
"under"~"higher than" 0.85), so a predicate the lexicon knows is expanded and must match
an expansion almost exactly (0.90; "beside" -> "close by" scores 1.0), while an unknown
predicate phrase is matched by meaning at 0.50 ("resting upon"~"lying on" 0.60). Whole
triplets need 0.50 ("books shelved"~"book lying on shelf" 0.53; unrelated below 0.2).
A request's ``threshold`` replaces every slot's default. Scores are rounded to 4 decimals.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.query import (
    GraphHit,
    ObjectHit,
    ParsedQuery,
    QueryRequest,
    QueryResult,
    RelationshipHit,
    SearchRequest,
    SearchResult,
    SlotMatch,
)

from .categories import is_known_category
from .errors import QueryError
from .index import GraphIndex, IndexCache, MergedIndex
from .parser import Slots, parse_pattern, parse_text
from .scoring import SCORE_DECIMALS, SlotScorer, evidence_mask, rank, spatial_mask
from .vocabulary import Encoder, Vocabulary


@dataclass(frozen=True)
class QueryConfig:
    """Calibrated thresholds (cosine similarity) and the engine's memory / size limits."""

    label_threshold: float = 0.60
    known_label_threshold: float = 0.70
    known_labels: tuple[str, ...] = ()  # categories added to the shipped 3DSSG / ScanNet lists
    predicate_threshold: float = 0.50
    lexicon_predicate_threshold: float = 0.90
    triplet_threshold: float = 0.50
    triplet_matching: bool = True
    triplet_prefilter: float = 0.40  # embed a triplet only if its subject or object label is this close
    # Cross-graph label searches would embed every near triplet of every graph on first use
    # (thousands of sentences, seconds to minutes on CPU), so search matches labels only unless asked.
    search_triplets: bool = False
    max_vocabulary: int = 100_000  # distinct strings per table (labels+predicates; triplets): 150 MB each
    max_cached_graphs: int = 10_000
    max_objects_per_graph: int = 10_000
    max_relationships_per_graph: int = 100_000
    max_search_graphs: int = 100_000


@dataclass
class _Plan:
    """A parsed request with its slot scorers and thresholds, shared by every graph it runs on."""

    slots: Slots | None
    parsed: ParsedQuery
    thresholds: dict[str, float]
    subject: SlotScorer | None = None
    predicate: SlotScorer | None = None
    object: SlotScorer | None = None
    triplet: SlotScorer | None = None
    sphere: tuple[np.ndarray, float] | None = None
    box: tuple[np.ndarray, np.ndarray] | None = None
    evidence: tuple[float, float] | None = None

    def term_scorers(self) -> list[SlotScorer]:
        """Scorers over the label / predicate table (the triplet table grows during a query: scored lazily)."""
        return [s for s in (self.subject, self.predicate, self.object) if s is not None]


@dataclass
class _Match:
    """One graph's matches as arrays: ranked object / relationship positions and what explains them."""

    index: GraphIndex
    objects: np.ndarray  # ranked object positions
    object_scores: np.ndarray  # [n_objects]
    object_relationship: np.ndarray | None  # best relationship per ranked object (pattern mode)
    relationships: np.ndarray  # ranked relationship positions
    relationship_scores: np.ndarray  # [n_relationships]
    object_sims: np.ndarray | None  # label similarity per object (label mode)
    slot_sims: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # per relationship
    distance: np.ndarray | None = None


def _r(value: float) -> float:
    return round(float(value), SCORE_DECIMALS)


class QueryEngine:
    """Answers ``QueryRequest`` / ``SearchRequest`` with ranked, explained hits. Thread-safe.

    The embedder loads on first use (``TextEmbedder.shared()`` unless one is given); label,
    predicate and triplet embeddings are cached per string, per-graph arrays per graph.
    """

    def __init__(self, config: QueryConfig | None = None, embedder: Encoder | None = None) -> None:
        self.config = config or QueryConfig()
        self._embedder = embedder
        self._lock = threading.RLock()
        self._terms: Vocabulary | None = None
        self._triplets: Vocabulary | None = None
        self._cache = IndexCache(self.config.max_cached_graphs)
        self._last_merged: MergedIndex | None = None  # the last search's arrays, reused for the same graphs

    # ----------------------------------------------------------------- public API
    def query(self, graph: SceneGraph, request: QueryRequest) -> QueryResult:
        """Match one graph; objects and relationships ranked best first, at most ``top_k`` of each."""
        with self._lock:
            plan = self._plan(request, triplets=self.config.triplet_matching)
            index = self._index(graph)
            match = self._match(plan, index, lambda rels: self._triplet_rows([(index, rels)])[0])
            objects, relationships = self._hits(plan, match, request.top_k)
            return QueryResult(
                graph_id=graph.id,
                parsed=plan.parsed,
                thresholds=plan.thresholds,
                objects=objects,
                relationships=relationships,
                total_objects=len(match.objects),
                total_relationships=len(match.relationships),
            )

    def search(self, graphs: Iterable[SceneGraph], request: SearchRequest) -> SearchResult:
        """Run one query over many graphs; graphs ranked by their best hit, at most ``max_graphs``."""
        wanted = set(request.graph_ids) if request.graph_ids is not None else None
        selected: list[SceneGraph] = []
        for graph in graphs:
            if wanted is None or graph.id in wanted:
                selected.append(graph)
                if len(selected) > self.config.max_search_graphs:
                    raise QueryError(
                        "too_many_graphs",
                        f"search is limited to {self.config.max_search_graphs} graphs",
                        {"limit": self.config.max_search_graphs},
                    )
        with self._lock:
            plan = self._plan(request, triplets=self.config.triplet_matching and self.config.search_triplets)
            indices = self._reuse_merged(selected) or self._index_all(selected)
            for scorer in plan.term_scorers():
                scorer.precompute_all()
            merged = self._merged(indices)
            match = self._match(plan, merged.index, lambda rels: self._merged_triplet_rows(merged, rels))
            best, hit_graphs = self._graph_scores(merged, match)
            ids = np.array([self._graph_id(merged.parts[g]) for g in hit_graphs.tolist()], dtype=str)
            order = hit_graphs[np.lexsort((ids, -np.round(best[hit_graphs], SCORE_DECIMALS)))]
            hits = []
            for g in order[: request.max_graphs].tolist():
                part = self._part(merged, match, g)
                objects, relationships = self._hits(plan, part, request.top_k)
                assert part.index.graph is not None
                hits.append(
                    GraphHit(
                        graph_id=part.index.graph.id,
                        score=_r(best[g]),
                        objects=objects,
                        relationships=relationships,
                    )
                )
            return SearchResult(
                parsed=plan.parsed,
                thresholds=plan.thresholds,
                graphs=hits,
                searched=len(selected),
                matched=len(hit_graphs),
            )

    def _reuse_merged(self, graphs: list[SceneGraph]) -> list[GraphIndex] | None:
        """The last search's indices if it searched these same graphs again (skips the per-graph cache look-ups)."""
        cached = self._last_merged
        terms, _ = self._vocabularies()
        if (
            cached is None
            or len(cached.parts) != len(graphs)
            or any(
                p.generation != terms.generation or not p.matches(g)
                for p, g in zip(cached.parts, graphs, strict=True)
            )
        ):
            return None
        return cached.parts

    def _merged(self, indices: list[GraphIndex]) -> MergedIndex:
        """The merged arrays of these indices, reused while the same indices are searched again."""
        cached = self._last_merged
        if (
            cached is not None
            and len(cached.parts) == len(indices)
            and all(a is b for a, b in zip(cached.parts, indices, strict=True))
        ):
            return cached
        self._last_merged = MergedIndex.merge(indices)
        return self._last_merged

    def _triplet_rows(self, requests: list[tuple[GraphIndex, np.ndarray]]) -> list[np.ndarray]:
        """Triplet-table rows for (graph, relationship positions) pairs, all valid in one table generation."""
        _, triplets = self._vocabularies()
        try:
            for _attempt in range(2):
                generation = triplets.generation
                rows = [index.triplet_rows_for(triplets, rels) for index, rels in requests]
                if triplets.generation == generation:
                    return rows
        except OverflowError as exc:
            raise QueryError("vocabulary_full", str(exc)) from exc
        raise QueryError(
            "vocabulary_full",
            f"the triplets to compare exceed max_vocabulary={self.config.max_vocabulary}",
        )

    def _merged_triplet_rows(self, merged: MergedIndex, rels: np.ndarray) -> np.ndarray:
        """Triplet rows for merged relationship positions, embedded graph by graph."""
        graph_of = merged.graph_of_relationships(rels)
        parts = np.unique(graph_of).tolist()
        requests = [(merged.parts[g], rels[graph_of == g] - merged.rel_offsets[g]) for g in parts]
        out = np.empty(len(rels), dtype=np.int64)
        for g, rows in zip(parts, self._triplet_rows(requests), strict=True):
            out[graph_of == g] = rows
        return out

    @staticmethod
    def _graph_id(index: GraphIndex) -> str:
        assert index.graph is not None
        return index.graph.id

    @staticmethod
    def _graph_scores(merged: MergedIndex, match: _Match) -> tuple[np.ndarray, np.ndarray]:
        """(best score per graph [n_graphs], -inf where none; graphs with a hit)."""
        best = np.full(len(merged.parts), -np.inf, dtype=np.float64)
        np.maximum.at(best, merged.graph_of_objects(match.objects), match.object_scores[match.objects])
        rels = match.relationships
        np.maximum.at(best, merged.graph_of_relationships(rels), match.relationship_scores[rels])
        return best, np.flatnonzero(best > -np.inf)

    @staticmethod
    def _part(merged: MergedIndex, match: _Match, g: int) -> _Match:
        """Graph ``g``'s share of a merged match, in graph-local positions (ranking order is kept)."""
        o0, o1 = merged.object_offsets[g], merged.object_offsets[g + 1]
        r0, r1 = merged.rel_offsets[g], merged.rel_offsets[g + 1]
        in_graph = (match.objects >= o0) & (match.objects < o1)
        best_rel = match.object_relationship[in_graph] - r0 if match.object_relationship is not None else None
        rels = match.relationships[(match.relationships >= r0) & (match.relationships < r1)]
        return _Match(
            index=merged.parts[g],
            objects=match.objects[in_graph] - o0,
            object_scores=match.object_scores[o0:o1],
            object_relationship=best_rel,
            relationships=rels - r0,
            relationship_scores=match.relationship_scores[r0:r1],
            object_sims=match.object_sims[o0:o1] if match.object_sims is not None else None,
            slot_sims={k: (s[r0:r1], v[r0:r1]) for k, (s, v) in match.slot_sims.items()},
            distance=match.distance[o0:o1] if match.distance is not None else None,
        )

    def parse(self, request: QueryRequest) -> ParsedQuery:
        """How the engine reads a request (no graph needed; does not load the embedder)."""
        slots = self._slots(request)
        return self._parsed(request, slots)

    def forget(self, graph_id: str) -> None:
        """Drop a graph's cached arrays (call after editing a graph in place)."""
        with self._lock:
            self._cache.forget(graph_id)
            self._last_merged = None

    # ----------------------------------------------------------------- planning
    @property
    def embedder(self) -> Encoder:
        if self._embedder is None:
            from graphwrit3r.model.query.text_embedding import TextEmbedder

            self._embedder = TextEmbedder.shared()
        return self._embedder

    def _vocabularies(self) -> tuple[Vocabulary, Vocabulary]:
        if self._terms is None or self._triplets is None:
            self._terms = Vocabulary(self.embedder, self.config.max_vocabulary)
            self._triplets = Vocabulary(self.embedder, self.config.max_vocabulary)
        return self._terms, self._triplets

    @staticmethod
    def _slots(request: QueryRequest) -> Slots | None:
        if request.text is not None:
            return parse_text(request.text)
        if request.pattern is not None:
            return parse_pattern(request.pattern)
        return None

    @staticmethod
    def _parsed(request: QueryRequest, slots: Slots | None) -> ParsedQuery:
        if slots is None:
            return ParsedQuery(source="spatial", mode="spatial")
        source = "text" if request.text is not None else "pattern"
        # only a subject -> label mode; otherwise pattern (an all-"*" pattern matches every relationship)
        mode = "label" if slots.subject is not None and not slots.is_pattern else "pattern"
        return ParsedQuery(
            source=source,
            mode=mode,
            subject=slots.subject,
            predicate=slots.predicate,
            object=slots.object,
            predicate_phrases=list(slots.predicate_phrases),
            text=slots.text if mode == "label" else None,
        )

    def _thresholds(
        self, request: QueryRequest, parsed: ParsedQuery, slots: Slots | None, triplets: bool
    ) -> dict[str, float]:
        cfg = self.config

        def label(phrase: str) -> float:
            known = is_known_category(phrase, cfg.known_labels)
            return cfg.known_label_threshold if known else cfg.label_threshold

        defaults: dict[str, float] = {}
        if parsed.mode == "label" and slots is not None and slots.subject is not None:
            defaults["label"] = label(slots.subject)
            if triplets:
                defaults["triplet"] = cfg.triplet_threshold
        elif parsed.mode == "pattern" and slots is not None:
            if slots.subject is not None:
                defaults["subject"] = label(slots.subject)
            if slots.predicate is not None:
                known = slots.predicate_in_lexicon
                defaults["predicate"] = cfg.lexicon_predicate_threshold if known else cfg.predicate_threshold
            if slots.object is not None:
                defaults["object"] = label(slots.object)
        if request.threshold is None:
            return defaults
        return dict.fromkeys(defaults, float(request.threshold))

    def _plan(self, request: QueryRequest, triplets: bool) -> _Plan:
        slots = self._slots(request)
        parsed = self._parsed(request, slots)
        thresholds = self._thresholds(request, parsed, slots, triplets)
        plan = _Plan(slots=slots, parsed=parsed, thresholds=thresholds, evidence=request.evidence_bounds)
        if request.within is not None:
            plan.sphere = (np.asarray(request.within.center, dtype=np.float64), float(request.within.radius))
        if request.inside is not None:
            plan.box = (
                np.asarray(request.inside.min, dtype=np.float64),
                np.asarray(request.inside.max, dtype=np.float64),
            )
        if slots is None:
            return plan
        terms, triplet_table = self._vocabularies()

        def scorer(vocabulary: Vocabulary, phrases: tuple[str, ...], kinds: bool = False) -> SlotScorer:
            return SlotScorer(vocabulary, phrases, self.embedder.encode(list(phrases)), kinds=kinds)

        if slots.subject is not None:
            plan.subject = scorer(terms, (slots.subject,), kinds=True)
        if parsed.mode == "pattern":
            if slots.predicate is not None:
                plan.predicate = scorer(terms, slots.predicate_phrases)
            if slots.object is not None:
                plan.object = scorer(terms, (slots.object,), kinds=True)
        elif "triplet" in thresholds and slots.text is not None:
            plan.triplet = scorer(triplet_table, (slots.text,))
        return plan

    # ----------------------------------------------------------------- indexing
    def _index(self, graph: SceneGraph) -> GraphIndex:
        cfg = self.config
        if (
            len(graph.objects) > cfg.max_objects_per_graph
            or len(graph.relationships) > cfg.max_relationships_per_graph
        ):
            raise QueryError(
                "graph_too_large",
                f"graph {graph.id} has {len(graph.objects)} objects and {len(graph.relationships)} relationships; "
                f"the limits are {cfg.max_objects_per_graph} and {cfg.max_relationships_per_graph}",
                {"graph_id": graph.id},
            )
        terms, _ = self._vocabularies()
        try:
            return self._cache.get(graph, terms)
        except OverflowError as exc:
            raise QueryError("vocabulary_full", str(exc), {"graph_id": graph.id}) from exc

    def _index_all(self, graphs: list[SceneGraph]) -> list[GraphIndex]:
        """Index every graph against one vocabulary generation (retry once if the vocabulary was reset)."""
        terms, _ = self._vocabularies()
        for _attempt in range(2):
            generation = terms.generation
            indices = [self._index(graph) for graph in graphs]
            if generation == terms.generation:
                return indices
        raise QueryError(
            "vocabulary_full",
            f"the graphs hold more distinct strings than max_vocabulary={self.config.max_vocabulary}",
        )

    # ----------------------------------------------------------------- matching
    def _match(
        self, plan: _Plan, index: GraphIndex, triplet_rows: Callable[[np.ndarray], np.ndarray]
    ) -> _Match:
        """Score one graph (or a merged index); ``triplet_rows`` embeds relationship sentences on demand."""
        keep, distance = spatial_mask(index.centers, plan.sphere, plan.box)
        keep &= evidence_mask(index.evidence, plan.evidence)
        n_objects, n_rels = len(index.label_rows), len(index.rel_subject)
        rel_keep = keep[index.rel_subject] if n_rels else np.zeros(0, dtype=bool)
        mode = plan.parsed.mode
        if mode == "spatial":
            ones = np.ones(n_objects, dtype=np.float32)
            objects = rank(ones, np.flatnonzero(keep), distance)
            rel_ones = np.ones(n_rels, dtype=np.float32)
            rels = rank(
                rel_ones,
                np.flatnonzero(rel_keep),
                distance[index.rel_subject] if distance is not None else None,
            )
            return _Match(index, objects, ones, None, rels, rel_ones, None, distance=distance)
        if mode == "label":
            assert plan.subject is not None
            sims, _ = plan.subject.score(index.label_rows)
            objects = rank(sims, np.flatnonzero(keep & (sims >= plan.thresholds["label"])), distance)
            rel_scores = np.zeros(n_rels, dtype=np.float32)
            rels = np.zeros(0, dtype=np.int64)
            slot_sims: dict[str, tuple[np.ndarray, np.ndarray]] = {}
            if plan.triplet is not None and n_rels:
                # only sentences about objects near the query in meaning can reach the triplet threshold
                near = (
                    np.maximum(sims[index.rel_subject], sims[index.rel_object])
                    >= self.config.triplet_prefilter
                )
                candidates = np.flatnonzero(rel_keep & near)
                candidate_sims, candidate_via = plan.triplet.score(triplet_rows(candidates))
                rel_scores = np.full(n_rels, -1.0, dtype=np.float32)
                rel_scores[candidates] = candidate_sims
                via = np.zeros(n_rels, dtype=np.int64)
                via[candidates] = candidate_via
                rels = rank(rel_scores, candidates[candidate_sims >= plan.thresholds["triplet"]])
                slot_sims["triplet"] = (rel_scores, via)
            return _Match(index, objects, sims, None, rels, rel_scores, sims, slot_sims, distance)
        return self._match_pattern(plan, index, rel_keep, distance)

    def _match_pattern(
        self, plan: _Plan, index: GraphIndex, rel_keep: np.ndarray, distance: np.ndarray | None
    ) -> _Match:
        n_rels = len(index.rel_subject)
        passing = rel_keep.copy()
        total = np.zeros(n_rels, dtype=np.float32)
        slot_sims: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name, scorer, rows in (
            ("subject", plan.subject, index.label_rows),
            ("predicate", plan.predicate, index.predicate_rows),
            ("object", plan.object, index.label_rows),
        ):
            if scorer is None:
                continue
            sims, via = scorer.score(rows)
            if name == "subject":
                sims, via = sims[index.rel_subject], via[index.rel_subject]
            elif name == "object":
                sims, via = sims[index.rel_object], via[index.rel_object]
            passing &= sims >= plan.thresholds[name]
            total += sims
            slot_sims[name] = (sims, via)
        scores = total / len(slot_sims) if slot_sims else np.ones(n_rels, dtype=np.float32)
        # ties: a relationship whose predicate matched the query phrase itself beats a lexicon expansion
        tiebreak = (slot_sims["predicate"][1] != 0).astype(np.int8) if "predicate" in slot_sims else None
        rels = rank(scores, np.flatnonzero(passing), tiebreak)
        subjects = index.rel_subject[rels]
        _, first = np.unique(subjects, return_index=True)
        order = np.sort(first)
        best_rel = rels[order]
        object_scores = np.full(len(index.label_rows), -np.inf, dtype=np.float32)
        object_scores[subjects[order]] = scores[best_rel]
        return _Match(
            index, subjects[order], object_scores, best_rel, rels, scores, None, slot_sims, distance
        )

    # ----------------------------------------------------------------- results
    def _spatial_why(self, plan: _Plan, match: _Match, position: int) -> list[SlotMatch]:
        assert match.index.graph is not None
        label = match.index.graph.objects[position].label
        why = []
        if plan.sphere is not None and match.distance is not None:
            center, radius = plan.sphere
            query = f"within {radius:g} m of ({', '.join(f'{c:g}' for c in center)})"
            why.append(
                SlotMatch(
                    slot="within",
                    query=query,
                    matched=label,
                    similarity=1.0,
                    distance=_r(match.distance[position]),
                )
            )
        if plan.box is not None:
            low, high = plan.box
            query = f"inside ({', '.join(f'{c:g}' for c in low)})..({', '.join(f'{c:g}' for c in high)})"
            why.append(SlotMatch(slot="inside", query=query, matched=label, similarity=1.0))
        if plan.evidence is not None:
            low, high = plan.evidence
            evidence = match.index.evidence[position]
            why.append(SlotMatch(slot="evidence", query=f"evidence {low:g}..{high:g}", matched=f"{label} ({evidence:.2f})",
                                 similarity=1.0))
        return why

    def _relationship_why(self, plan: _Plan, match: _Match, rel: int) -> list[SlotMatch]:
        index, slots = match.index, plan.slots
        assert index.graph is not None
        objects, relationship = index.graph.objects, index.graph.relationships[rel]
        why = []
        for name, (sims, via) in match.slot_sims.items():
            if name == "triplet":
                query, matched, phrase = plan.parsed.text or "", index.triplet_text(rel), None
            elif name == "predicate":
                assert slots is not None and plan.predicate is not None
                query, matched = slots.predicate or "", relationship.predicate
                phrase = plan.predicate.phrases[int(via[rel])]
                phrase = None if phrase == query else phrase
            else:
                position = index.rel_subject[rel] if name == "subject" else index.rel_object[rel]
                query = getattr(slots, name) or ""
                matched, phrase = objects[position].label, None
            why.append(
                SlotMatch(slot=name, query=query, matched=matched, similarity=_r(sims[rel]), via=phrase)
            )
        return why + self._spatial_why(plan, match, int(index.rel_subject[rel]))

    def _hits(self, plan: _Plan, match: _Match, top_k: int) -> tuple[list[ObjectHit], list[RelationshipHit]]:
        index = match.index
        assert index.graph is not None, "hits are built per graph, never from a merged index"
        objects, relationships = index.graph.objects, index.graph.relationships
        object_hits = []
        for rank_position, position in enumerate(match.objects[:top_k].tolist()):
            relationship = None
            if match.object_relationship is not None:
                best = int(match.object_relationship[rank_position])
                relationship = relationships[best]
                why = self._relationship_why(plan, match, best)
            else:
                why = []
                if match.object_sims is not None and plan.subject is not None:
                    why.append(
                        SlotMatch(
                            slot="label",
                            query=plan.subject.phrases[0],
                            matched=objects[position].label,
                            similarity=_r(match.object_sims[position]),
                        )
                    )
                why += self._spatial_why(plan, match, position)
            object_hits.append(
                ObjectHit(
                    object=objects[position],
                    score=_r(match.object_scores[position]),
                    why=why,
                    relationship=relationship,
                )
            )
        rel_hits = []
        for rel in match.relationships[:top_k].tolist():
            rel_hits.append(
                RelationshipHit(
                    relationship=relationships[rel],
                    subject=objects[index.rel_subject[rel]],
                    object=objects[index.rel_object[rel]],
                    text=index.triplet_text(rel),
                    score=_r(match.relationship_scores[rel]),
                    why=self._relationship_why(plan, match, rel),
                )
            )
        return object_hits, rel_hits
