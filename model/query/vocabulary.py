"""A growing table of embedded strings, so graphs store integer rows instead of vectors.

Labels and predicates repeat across graphs ("chair", "standing on"), so every distinct
string is embedded once and each graph keeps an int array of rows. Scoring a query is then
one small matrix product over the distinct strings plus a gather, for one graph or a
thousand. The table is bounded: past ``max_strings`` it is cleared and ``generation`` bumps,
which tells holders of row arrays (``GraphIndex``) to rebuild.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from graphwrit3r.model.query.text_embedding import EMBEDDING_DIM


class Encoder(Protocol):
    def encode(self, texts: Sequence[str]) -> np.ndarray: ...


class Vocabulary:
    """String -> row of an L2-normalised float32 matrix [n, 384]."""

    def __init__(self, encoder: Encoder, max_strings: int) -> None:
        if max_strings < 1:
            raise ValueError("max_strings must be >= 1")
        self._encoder = encoder
        self.max_strings = max_strings
        self._rows: dict[str, int] = {}
        self._texts: list[str] = []
        self._matrix = np.zeros((64, EMBEDDING_DIM), dtype=np.float32)
        self.generation = 0

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def matrix(self) -> np.ndarray:
        """The embedded rows [len(self), 384] (a view; do not write to it)."""
        return self._matrix[: len(self._rows)]

    def texts(self, rows: np.ndarray | None = None) -> list[str]:
        """The string of each row (all rows when ``rows`` is None)."""
        return list(self._texts) if rows is None else [self._texts[r] for r in rows]

    def clear(self) -> None:
        self._rows.clear()
        self._texts.clear()
        self.generation += 1

    def rows(self, texts: Sequence[str]) -> np.ndarray:
        """Row of each text (int64 [len(texts)]), embedding unseen texts in one batch."""
        missing = [t for t in dict.fromkeys(texts) if t not in self._rows]
        if missing:
            if len(self._rows) + len(missing) > self.max_strings:
                self.clear()
                missing = list(dict.fromkeys(texts))
                if len(missing) > self.max_strings:
                    raise OverflowError(
                        f"{len(missing)} distinct strings exceed max_strings={self.max_strings}"
                    )
            self._append(missing, self._encoder.encode(missing))
        rows = self._rows
        return np.array([rows[t] for t in texts], dtype=np.int64)

    def _append(self, texts: list[str], vectors: np.ndarray) -> None:
        start = len(self._rows)
        needed = start + len(texts)
        if needed > len(self._matrix):
            grown = np.zeros((max(needed, 2 * len(self._matrix)), EMBEDDING_DIM), dtype=np.float32)
            grown[:start] = self._matrix[:start]
            self._matrix = grown
        self._matrix[start:needed] = vectors
        for offset, text in enumerate(texts):
            self._rows[text] = start + offset
        self._texts.extend(texts)
