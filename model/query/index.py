"""Per-graph arrays for vectorised scoring, and a bounded cache of them.

A ``GraphIndex`` turns a ``SceneGraph`` into int arrays (label row per object, subject /
object position and predicate row per relationship) and a centre matrix, so a query over
1,000 relationships is a few numpy gathers and comparisons instead of a Python loop.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from graphwrit3r.schemas.graph import SceneGraph

from .vocabulary import Vocabulary

GraphStamp = tuple[str, str, int, int]


def graph_stamp(graph: SceneGraph) -> GraphStamp:
    """What identifies a stored graph's content cheaply: id, creation time and sizes.

    Stored graphs are immutable (the server gives every new or imported graph a fresh id and
    timestamp), so a graph re-read from storage, a different object, still hits the cache.
    Code that edits a graph in place must call ``QueryEngine.forget(graph_id)``.
    """
    return (graph.id, graph.created_at.isoformat(), len(graph.objects), len(graph.relationships))


def triplet_text(subject_label: str, predicate: str, object_label: str) -> str:
    """The sentence embedded for whole-triplet matching, e.g. 'book lying on shelf'."""
    return f"{subject_label} {predicate} {object_label}"


@dataclass
class GraphIndex:
    """Rows into the engine's vocabularies for one graph; valid while ``generation`` matches."""

    graph: SceneGraph | None  # None for a merged index (see ``merge``)
    stamp: GraphStamp | None
    generation: int
    label_rows: np.ndarray  # int64 [n_objects]
    centers: np.ndarray  # float64 [n_objects, 3]
    evidence: np.ndarray  # float64 [n_objects], NaN where the object carries no grounding score
    rel_subject: np.ndarray  # int64 [n_relationships], positions into graph.objects
    rel_object: np.ndarray  # int64 [n_relationships]
    predicate_rows: np.ndarray  # int64 [n_relationships]
    triplet_rows: np.ndarray | None = field(default=None)  # per relationship, -1 = not embedded yet
    triplet_generation: int = -1

    @classmethod
    def build(cls, graph: SceneGraph, terms: Vocabulary) -> GraphIndex:
        objects = graph.objects
        labels = [obj.label.strip() for obj in objects]
        position = {obj.id: i for i, obj in enumerate(objects)}
        rels = graph.relationships
        predicates = [rel.predicate.strip() for rel in rels]
        rel_subject = np.array([position[r.subject] for r in rels], dtype=np.int64)
        rel_object = np.array([position[r.object] for r in rels], dtype=np.int64)
        rows = terms.rows(labels + predicates)
        centers = np.array([obj.center for obj in objects], dtype=np.float64).reshape(len(objects), 3)
        evidence = np.array([np.nan if obj.evidence is None else obj.evidence for obj in objects], dtype=np.float64)
        return cls(
            graph=graph,
            stamp=graph_stamp(graph),
            generation=terms.generation,
            label_rows=rows[: len(labels)],
            centers=centers,
            evidence=evidence,
            rel_subject=rel_subject,
            rel_object=rel_object,
            predicate_rows=rows[len(labels) :],
        )

    def triplet_text(self, rel: int) -> str:
        """Relationship ``rel`` as a sentence, e.g. 'book lying on shelf'."""
        assert self.graph is not None
        objects, relationship = self.graph.objects, self.graph.relationships[rel]
        subject, obj = objects[int(self.rel_subject[rel])], objects[int(self.rel_object[rel])]
        return triplet_text(subject.label.strip(), relationship.predicate.strip(), obj.label.strip())

    def matches(self, graph: SceneGraph) -> bool:
        """Whether this index describes ``graph`` (the same object, or the same stored graph re-read)."""
        return self.graph is graph or self.stamp == graph_stamp(graph)

    def triplet_rows_for(self, vocabulary: Vocabulary, rels: np.ndarray) -> np.ndarray:
        """Rows of relationships ``rels`` as whole-triplet sentences, embedding only those not seen yet.

        Embedding a sentence is the one costly step (~ms each on CPU), so only the relationships
        a query could match are embedded, once; a vocabulary reset (new generation) starts over.
        """
        for _attempt in range(2):
            if self.triplet_rows is None or self.triplet_generation != vocabulary.generation:
                self.triplet_rows = np.full(len(self.rel_subject), -1, dtype=np.int64)
                self.triplet_generation = vocabulary.generation
            missing = rels[self.triplet_rows[rels] < 0]
            if len(missing):
                rows = vocabulary.rows([self.triplet_text(int(rel)) for rel in missing])
                if vocabulary.generation != self.triplet_generation:
                    continue  # the vocabulary was reset: every stored row is stale, start over
                self.triplet_rows[missing] = rows
            return self.triplet_rows[rels]
        raise OverflowError("the triplet vocabulary was reset twice while embedding one graph's sentences")


@dataclass
class MergedIndex:
    """Many graphs' arrays concatenated, so one search scores every graph with one set of numpy ops.

    Object ``i`` of graph ``g`` sits at ``object_offsets[g] + i`` (relationships likewise),
    and relationship ends point at merged object positions.
    """

    index: GraphIndex
    parts: list[GraphIndex]
    object_offsets: np.ndarray  # int64 [n_graphs + 1]
    rel_offsets: np.ndarray  # int64 [n_graphs + 1]

    @classmethod
    def merge(cls, parts: list[GraphIndex]) -> MergedIndex:
        object_offsets = np.zeros(len(parts) + 1, dtype=np.int64)
        object_offsets[1:] = np.cumsum([len(p.label_rows) for p in parts])
        rel_offsets = np.zeros(len(parts) + 1, dtype=np.int64)
        rel_offsets[1:] = np.cumsum([len(p.rel_subject) for p in parts])
        rel_shift = np.repeat(object_offsets[:-1], np.diff(rel_offsets))

        def cat(arrays: list[np.ndarray], dtype: type, width: int = 0) -> np.ndarray:
            if arrays:
                return np.concatenate(arrays)
            return np.zeros((0, width) if width else 0, dtype=dtype)

        index = GraphIndex(
            graph=None,
            stamp=None,
            generation=parts[0].generation if parts else -1,
            label_rows=cat([p.label_rows for p in parts], np.int64),
            centers=cat([p.centers for p in parts], np.float64, 3),
            evidence=cat([p.evidence for p in parts], np.float64),
            rel_subject=cat([p.rel_subject for p in parts], np.int64) + rel_shift,
            rel_object=cat([p.rel_object for p in parts], np.int64) + rel_shift,
            predicate_rows=cat([p.predicate_rows for p in parts], np.int64),
        )
        return cls(index=index, parts=parts, object_offsets=object_offsets, rel_offsets=rel_offsets)

    def graph_of_objects(self, positions: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.object_offsets, positions, side="right") - 1

    def graph_of_relationships(self, positions: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.rel_offsets, positions, side="right") - 1


class IndexCache:
    """LRU of ``GraphIndex`` by graph id. A hit needs the same graph object or ``graph_stamp``, and vocabulary generation.

    Graphs are treated as immutable: a caller that edits one in place must ``forget`` it.
    """

    def __init__(self, max_graphs: int) -> None:
        self.max_graphs = max_graphs
        self._entries: OrderedDict[str, GraphIndex] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, graph: SceneGraph, terms: Vocabulary) -> GraphIndex:
        entry = self._entries.get(graph.id)
        if entry is not None and entry.generation == terms.generation and entry.matches(graph):
            self._entries.move_to_end(graph.id)
            return entry
        entry = GraphIndex.build(graph, terms)
        self._entries[graph.id] = entry
        self._entries.move_to_end(graph.id)
        while len(self._entries) > self.max_graphs:
            self._entries.popitem(last=False)
        return entry

    def forget(self, graph_id: str) -> None:
        self._entries.pop(graph_id, None)

    def clear(self) -> None:
        self._entries.clear()
