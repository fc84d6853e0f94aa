"""Word-level kinds: "coffee table", "dining table" and "side table" are tables.

Why: a sentence embedding scores a compound against its head noun lower than against a
synonym ("table"~"coffee table" 0.66, under the 0.70 a known category needs, while
"table"~"desk" passes), so asking for tables misses most of them. English compounds put the
kind last, so a label whose last words are the query's words (either side in a plural form)
is a kind of it and scores at least ``KIND_SCORE``: below an exact label (1.0), above the
thresholds, so kinds rank ahead of mere neighbours in meaning. "table lamp" ends in "lamp"
and "tv stand" in "stand", so neither is taken for a table or a tv.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from .categories import singular_forms

KIND_SCORE = 0.85
_WORD = re.compile(r"[a-z0-9]+")


def _words(text: str) -> list[str]:
    return _WORD.findall(text.lower())


def _same_noun(a: str, b: str) -> bool:
    return bool(set(singular_forms(a)) & set(singular_forms(b)))


def is_kind_of(label: str, phrase: str) -> bool:
    """Whether ``label`` is a compound that ends in ``phrase`` ("coffee tables" ends in "table")."""
    label_words, phrase_words = _words(label), _words(phrase)
    if not phrase_words or len(label_words) <= len(phrase_words):
        return False
    tail = label_words[-len(phrase_words):]
    return tail[:-1] == phrase_words[:-1] and _same_noun(tail[-1], phrase_words[-1])


def with_kinds(sims: np.ndarray, texts: Sequence[str], phrases: Sequence[str]) -> np.ndarray:
    """``sims`` [m] raised to ``KIND_SCORE`` where ``texts[i]`` is a kind of one of ``phrases``."""
    kinds = np.fromiter((any(is_kind_of(t, p) for p in phrases) for t in texts), dtype=bool, count=len(texts))
    if not kinds.any():
        return sims
    return np.where(kinds, np.maximum(sims, np.float32(KIND_SCORE)), sims).astype(sims.dtype, copy=False)
