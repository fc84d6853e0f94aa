"""Vectorised slot scoring: cosine similarity of vocabulary rows against a slot's phrases.

A slot (subject, predicate, object, triplet) holds one or more query phrases (the predicate
"on" expands to "standing on", "lying on", ...). A vocabulary row's similarity to the slot
is its best cosine over those phrases; ``via`` remembers which phrase won, for ``why``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinds import with_kinds
from .vocabulary import Vocabulary

SCORE_DECIMALS = 4


def best_over_phrases(vectors: np.ndarray, phrases: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(best cosine [m], index of the best phrase [m]) of each row of ``vectors`` [m, d] over ``phrases`` [k, d]."""
    if len(vectors) == 0:
        return np.zeros(0, dtype=np.float32), np.zeros(0, dtype=np.int64)
    sims = vectors @ phrases.T
    via = sims.argmax(axis=1)
    return sims[np.arange(len(vectors)), via], via


@dataclass
class SlotScorer:
    """Scores rows of one vocabulary against one slot. ``full`` precomputes every row (cross-graph search).

    ``kinds``: an object slot, where a compound label counts as a kind of the phrase (``kinds.py``).
    """

    vocabulary: Vocabulary
    phrases: tuple[str, ...]
    phrase_vectors: np.ndarray
    kinds: bool = False
    _all_sims: np.ndarray | None = None
    _all_via: np.ndarray | None = None

    def precompute_all(self) -> None:
        """Score the whole vocabulary once, so each graph is a gather (call after all graphs are indexed)."""
        self._all_sims, self._all_via = best_over_phrases(self.vocabulary.matrix, self.phrase_vectors)
        if self.kinds:
            self._all_sims = with_kinds(self._all_sims, self.vocabulary.texts(), self.phrases)

    def score(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(similarity, phrase index) per row."""
        if self._all_sims is not None and self._all_via is not None:
            return self._all_sims[rows], self._all_via[rows]
        if len(rows) == 0:
            return np.zeros(0, dtype=np.float32), np.zeros(0, dtype=np.int64)
        unique, inverse = np.unique(rows, return_inverse=True)
        sims, via = best_over_phrases(self.vocabulary.matrix[unique], self.phrase_vectors)
        if self.kinds:
            sims = with_kinds(sims, self.vocabulary.texts(unique), self.phrases)
        return sims[inverse], via[inverse]


def spatial_mask(
    centers: np.ndarray,
    sphere: tuple[np.ndarray, float] | None,
    box: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """(kept [n] bool, distance to the sphere centre [n] or None). Bounds are inclusive."""
    keep = np.ones(len(centers), dtype=bool)
    distance = None
    if sphere is not None:
        point, radius = sphere
        distance = np.linalg.norm(centers - point, axis=1) if len(centers) else np.zeros(0)
        keep &= distance <= radius
    if box is not None:
        low, high = box
        keep &= np.all((centers >= low) & (centers <= high), axis=1)
    return keep, distance


def evidence_mask(evidence: np.ndarray, bounds: tuple[float, float] | None) -> np.ndarray:
    """Objects whose evidence lies in ``bounds`` (inclusive); unscored objects (NaN) never do."""
    if bounds is None:
        return np.ones(len(evidence), dtype=bool)
    low, high = bounds
    with np.errstate(invalid="ignore"):
        return (evidence >= low) & (evidence <= high)


def rank(scores: np.ndarray, candidates: np.ndarray, tiebreak: np.ndarray | None = None) -> np.ndarray:
    """``candidates`` (indices) ordered best score first; ties by ``tiebreak`` ascending, then index.

    Scores compare at ``SCORE_DECIMALS`` (as reported), so float noise between two exact
    matches (1.0 vs 0.99999994) does not decide their order.
    """
    if len(candidates) == 0:
        return candidates
    keys = [candidates, -np.round(scores[candidates], SCORE_DECIMALS)]
    if tiebreak is not None:
        keys.insert(1, tiebreak[candidates])
    return candidates[np.lexsort(keys)]
