"""Confidences from deferred log-probabilities equal the ones computed at every step, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from graphwrit3r.model.generation import decoding
from graphwrit3r.model.generation.decoding import _TokenSpans


def _eager_logprob(token: int, masked: np.ndarray) -> float:
    scores = torch.from_numpy(masked)
    return float(scores[token] - torch.logsumexp(scores, 0))


def _steps(count: int, vocab: int, seed: int = 0):
    """(start, end, token, masked logits) of ``count`` greedy steps, some tokens empty."""
    rng = np.random.default_rng(seed)
    pos = 0
    for _ in range(count):
        masked = np.where(rng.random(vocab) < 0.3, rng.normal(0, 3, vocab), -np.inf).astype(np.float32)
        token = int(masked.argmax())
        width = int(rng.integers(0, 4))
        yield pos, pos + width, token, masked
        pos += width


@pytest.mark.parametrize("held_bytes", [64 << 20, 1])  # all held, or resolved early at the bound
def test_deferred_confidences_equal_eager_ones(monkeypatch, held_bytes):
    monkeypatch.setattr(decoding, "HELD_LOGITS_BYTES", held_bytes)
    vocab = 300
    spans = _TokenSpans(vocab)
    eager: list[tuple[int, int, float]] = []
    for i, (start, end, token, masked) in enumerate(_steps(80, vocab)):
        if i % 5 == 0:  # a forced token
            spans.append(start, end, 0.0)
            eager.append((start, end, 0.0))
        else:
            spans.append(start, end, None, (token, masked.copy()))
            eager.append((start, end, _eager_logprob(token, masked)))
    end_byte = eager[-1][1]
    for lo, hi in [(0, 5), (3, 17), (10, 11), (40, end_byte), (0, end_byte), (7, 7)]:
        expected = float(math.exp(sum(lp for s, e, lp in eager if s < hi and e > lo)))
        assert spans.confidence(lo, hi) == expected


def test_released_tokens_are_not_held_and_later_ones_still_resolve():
    vocab = 50
    spans = _TokenSpans(vocab)
    steps = list(_steps(20, vocab, seed=1))
    for start, end, token, masked in steps:
        spans.append(start, end, None, (token, masked.copy()))
    cut = steps[10][1]
    spans.release_before(cut)
    later = [(s, e, _eager_logprob(t, m)) for s, e, t, m in steps if e > cut]
    lo, hi = cut, steps[-1][1]
    assert spans.confidence(lo, hi) == float(math.exp(sum(lp for s, e, lp in later if s < hi and e > lo)))
    with pytest.raises(RuntimeError, match="released"):
        spans.confidence(0, cut)
