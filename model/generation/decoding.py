"""The decode loop: KV-cached Qwen2 steps under llguidance grammars, for one or many scenes.

Why our own loop instead of ``model.generate``: tokens the grammar forces (JSON keys, the next
object id, ...) are fed in the same forward as the sampled token that precedes them, so a scene
costs one forward per *choice*, not per token; the grammar switches to a relationship grammar
built from the decoded ids mid-stream; and every closed element is yielded at once.
"""

from __future__ import annotations

import bisect
import math
import os
import re
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import llguidance
import llguidance.hf
import numpy as np
import torch
from transformers import DynamicCache

from graphwrit3r.model.generation.static_kv import PromptKV, StaticKVDecoder, supports_static_kv
from graphwrit3r.model.language.codec import (
    OBJECT_PATTERN,
    RELATIONSHIP_PATTERN,
    RELATIONSHIPS_OPEN,
    parse_object,
    parse_relationship,
)
from graphwrit3r.model.language.grammar import BinVocabulary, objects_grammar, relationships_grammar
from graphwrit3r.schemas.decoder_language import LANGUAGE, BinnedObject, BinnedRelationship
from graphwrit3r.schemas.options import GenerateOptions

CLOSE_RESERVE_TOKENS = 100  # worst-case tokens to finish an element and close the JSON
_OBJECT = re.compile(OBJECT_PATTERN.pattern.encode())
_RELATIONSHIP = re.compile(RELATIONSHIP_PATTERN.pattern.encode())
_RELATIONSHIPS_OPEN = RELATIONSHIPS_OPEN.encode()
_BIG_ENDIAN = sys.byteorder == "big"
_MINUS_INF = np.float32(-np.inf)


class GenerationCancelled(RuntimeError):
    """Raised when ``should_stop`` asked the decoder to stop."""


@dataclass
class DecodeEvent:
    """One thing that happened while decoding scene ``scene`` (index in the batch).

    The decode loop's "object" and "relationship" events carry the parsed models (``BinnedObject``,
    ``BinnedRelationship``) for the writer to place; the writer's own events carry the placed
    elements' JSON, as the stream sends them, and its "graph" event the ``SceneGraph`` itself.
    """

    type: str  # "stage" | "progress" | "object" | "relationship" | "graph"
    data: dict
    scene: int = 0


@dataclass
class DecodeRequest:
    """What the loop needs for one scene: its prompt embeddings and options."""

    prompt_embeds: torch.Tensor  # [T, H]
    options: GenerateOptions
    given_objects: list[BinnedObject] | None = None  # relation-only mode: already in the prompt
    end_objects: Callable[[], bool] | None = None  # True: close the objects list after the current object
    keep_prompt_kv: bool = False  # hand the prompt's keys and values back (``DecodeResult.prompt_kv``)
    prompt_kv: PromptKV | None = None  # an earlier pass's prompt that this prompt starts with: not computed again


@dataclass
class DecodeResult:
    objects: list[BinnedObject] = field(default_factory=list)
    object_confidence: list[float] = field(default_factory=list)
    relationships: list[BinnedRelationship] = field(default_factory=list)
    relationship_confidence: list[float] = field(default_factory=list)
    tokens: int = 0
    text: str = ""
    stop_reason: str = ""
    prompt_kv: PromptKV | None = None  # when the request asked for it and the static KV cache ran


class GrammarTokenizer:
    """The llguidance view of a HF tokenizer plus the id sets the loop needs (built once per model)."""

    def __init__(self, hf_tokenizer, bins: BinVocabulary) -> None:
        self.hf = hf_tokenizer
        self.ll = llguidance.hf.from_tokenizer(hf_tokenizer)
        self.bins = bins
        self.vocab_size = self.ll.vocab_size
        # Bytes, not text: a multi-byte character may be split across byte-level tokens.
        self.token_bytes = [self.ll.decode_bytes([i]) for i in range(self.vocab_size)]
        self.closing_tokens = np.array([b[:1] in (b"}", b"]") and b"{" not in b for b in self.token_bytes], dtype=bool)

    def matcher(self, grammar: str) -> llguidance.LLMatcher:
        matcher = llguidance.LLMatcher(self.ll, llguidance.LLMatcher.grammar_from_lark(grammar), log_level=0)
        if matcher.is_error():
            raise ValueError(f"invalid grammar: {matcher.get_error()}")
        return matcher


class MaskBuffers:
    """Token masks of a batch: llguidance writes each row's bitmask in place, into a buffer
    allocated once, and ``allowed`` unpacks it into bools in one numpy pass.

    The matcher writes through a raw pointer rather than ``llguidance.torch``: that module compiles
    a kernel with ``torch.compile`` at import, which pulls in inductor (about a second of cold start).
    The per-step row work is numpy on views of the same buffers: on a vocabulary of a few thousand
    tokens each op costs its dispatch, and numpy's is a fraction of torch's.
    """

    def __init__(self, batch: int, gtok: GrammarTokenizer) -> None:
        self.vocab = gtok.vocab_size
        words = (self.vocab + 31) // 32
        self.bitmask = torch.full((batch, words), -1, dtype=torch.int32)
        self._bitmask = self.bitmask.numpy()
        self._row_ptr = [self.bitmask[row].data_ptr() for row in range(batch)]
        self._row_bytes = words * 4
        self.work = np.empty((batch, self.vocab), dtype=np.float32)

    def allowed(self, row: int, matcher: llguidance.LLMatcher) -> np.ndarray:
        """Bool [vocab]: the tokens ``matcher`` allows now."""
        matcher.unsafe_compute_mask_ptr(self._row_ptr[row], self._row_bytes)
        words = self._bitmask[row]
        if _BIG_ENDIAN:  # token i is bit i % 32 of word i // 32: little-endian bytes put it at bit i of the row
            words = words.byteswap()
        # one pass; unpacking with shifts and compares took several ops over a [words, 32] int32 array
        return np.unpackbits(words.view(np.uint8), count=self.vocab, bitorder="little").view(bool)


HELD_LOGITS_BYTES = 64 << 20  # per scene: greedy steps whose log-probability may still be asked for


class _TokenSpans:
    """The byte span of every decoded token and its log-probability, computed only when asked for.

    Only the tokens inside an element's label or predicate feed a confidence, a few in thirty; a
    greedy step keeps its masked logits row instead, and the log-softmax (a float32 reduction
    over the vocabulary, dearer than the argmax) runs when a confidence needs it, with the same
    op on the same values, so confidences are bit-identical to computing it every step. What no
    later element can overlap is released, and at most ``HELD_LOGITS_BYTES`` is held.
    """

    def __init__(self, vocab: int) -> None:
        self.starts: list[int] = []
        self.ends: list[int] = []
        self.logprobs: list[float | None] = []
        self._inputs: list[tuple[int, np.ndarray] | None] = []
        self._held = 0  # spans before this index hold no inputs
        self._max_held = max(16, HELD_LOGITS_BYTES // max(1, 4 * vocab))

    def append(self, start: int, end: int, logprob: float | None,
               inputs: tuple[int, np.ndarray] | None = None) -> None:
        """One token; ``inputs`` (token, its masked logits) instead of ``logprob`` defers its log-softmax."""
        self.starts.append(start)
        self.ends.append(end)
        self.logprobs.append(logprob)
        self._inputs.append(inputs)
        if inputs is not None and len(self._inputs) - self._held > self._max_held:
            self._resolve(self._held)
            self._held += 1

    def _resolve(self, k: int) -> float:
        logprob = self.logprobs[k]
        if logprob is None:
            inputs = self._inputs[k]
            if inputs is None:
                raise RuntimeError("a released token's log-probability was asked for")
            token, masked_logits = inputs
            scores = torch.from_numpy(masked_logits)
            logprob = self.logprobs[k] = float(scores[token] - torch.logsumexp(scores, 0))
            self._inputs[k] = None
        return logprob

    def confidence(self, start: int, end: int) -> float:
        """exp of the summed log-probabilities of the tokens overlapping bytes [start, end)."""
        first = bisect.bisect_right(self.ends, start)  # starts and ends only grow
        stop = bisect.bisect_left(self.starts, end)
        return float(math.exp(sum(self._resolve(k) for k in range(first, stop))))

    def release_before(self, pos: int) -> None:
        """Drop the inputs of tokens ending at or before byte ``pos``: no later element overlaps them."""
        while self._held < len(self.ends) and self.ends[self._held] <= pos:
            self._inputs[self._held] = None
            self._held += 1


class _SceneState:
    """Grammar, text and parse position of one scene being decoded."""

    def __init__(self, index: int, request: DecodeRequest, gtok: GrammarTokenizer) -> None:
        self.index = index
        self.request = request
        self.options = request.options
        self.gtok = gtok
        self.result = DecodeResult()
        self.data = bytearray()
        self.spans = _TokenSpans(gtok.vocab_size)
        self.parse_pos = 0
        self.scanned = 0  # bytes of ``data`` closed_elements has seen
        self.settled = False  # forced tokens consumed and no token sampled since
        self.finished = False
        self.generator: torch.Generator | None = None
        if self.options.temperature > 0:
            self.generator = torch.Generator().manual_seed(self.options.seed if self.options.seed is not None else 0)
        if request.given_objects is not None:
            self.phase = 2
            self.result.objects = list(request.given_objects)
            self.result.object_confidence = [1.0] * len(request.given_objects)
            self.data += LANGUAGE.relationships_open.encode()  # relationships are parsed from here on
            self.parse_pos = len(self.data)
            self.matcher = self._relationship_matcher()
        else:
            self.phase = 1
            grammar = objects_grammar(gtok.bins, self.options.max_objects, self.options.labels)
            self.matcher = gtok.matcher(grammar)

    def _relationship_matcher(self) -> llguidance.LLMatcher:
        ids = [o.id for o in self.result.objects]
        grammar = relationships_grammar(
            self.gtok.bins, ids, self.options.max_relationships, self.options.predicates
        )
        return self.gtok.matcher(grammar)

    @property
    def closing(self) -> bool:
        if self.phase == 1 and self.request.end_objects is not None and self.request.end_objects():
            return True
        return self.result.tokens + CLOSE_RESERVE_TOKENS >= self.options.max_new_tokens

    def forced_tokens(self) -> list[int]:
        """Consume and return every token the grammar forces now (switching phase when due).

        Once it has run, nothing is forced until the next sampled token (``settled``), so the
        loop's call at the top of the next step costs nothing.
        """
        if self.settled:
            return []
        forced: list[int] = []
        while not self.finished:
            if self.matcher.is_stopped():
                if self.phase == 1:
                    self.phase = 2
                    self.matcher = self._relationship_matcher()
                    continue
                self.finished = True
                self.result.stop_reason = "complete"
                break
            ff = self.matcher.compute_ff_tokens()
            if not ff:
                break
            if not self.matcher.consume_tokens(ff):
                raise RuntimeError(f"grammar rejected its own forced tokens: {self.matcher.get_error()}")
            forced.extend(ff)
            for t in ff:
                self._append(t, 0.0)
        self.settled = True
        return forced

    def allowed(self, masks: MaskBuffers) -> np.ndarray:
        mask = masks.allowed(self.index, self.matcher)
        if self.closing:
            closers = mask & self.gtok.closing_tokens
            if closers.any():
                return closers
        return mask

    def sample(self, logits: np.ndarray, masks: MaskBuffers) -> int:
        """Pick the next token from ``logits`` under the grammar (greedy, or by temperature and top-p)."""
        mask = self.allowed(masks)
        vocab = min(logits.shape[0], mask.shape[0])
        mask = mask[:vocab]
        if self.options.temperature <= 0:
            masked = np.where(mask, logits[:vocab], _MINUS_INF)  # a fresh row: the deferred log-softmax keeps it
            token = int(masked.argmax())
            if masked[token] == -np.inf:
                raise RuntimeError("grammar allows no token")
            if not self.matcher.consume_token(token):
                raise RuntimeError(f"grammar rejected a token it allowed: {self.matcher.get_error()}")
            self.settled = False
            self._append(token, None, (token, masked))
            return token
        work = masks.work[self.index, :vocab]
        work.fill(-np.inf)
        np.copyto(work, logits[:vocab], where=mask)
        if not mask.any():
            raise RuntimeError("grammar allows no token")
        scaled = torch.from_numpy(work) / self.options.temperature
        logprobs = torch.log_softmax(scaled, dim=-1)
        probs = logprobs.exp()
        if self.options.top_p < 1.0:
            sorted_probs, order = torch.sort(probs, descending=True)
            keep = torch.cumsum(sorted_probs, 0) - sorted_probs < self.options.top_p
            keep[0] = True
            probs = torch.zeros_like(probs).scatter(0, order[keep], sorted_probs[keep])
        token = int(torch.multinomial(probs, 1, generator=self.generator))
        logprob = float(logprobs[token])
        if not self.matcher.consume_token(token):
            raise RuntimeError(f"grammar rejected a token it allowed: {self.matcher.get_error()}")
        self.settled = False
        self._append(token, logprob)
        return token

    def _append(self, token: int, logprob: float | None, inputs: tuple[int, np.ndarray] | None = None) -> None:
        start = len(self.data)
        self.data += self.gtok.token_bytes[token] if token < len(self.gtok.token_bytes) else b""
        self.spans.append(start, len(self.data), logprob, inputs)
        self.result.tokens += 1

    def closed_elements(self) -> Iterator[DecodeEvent]:
        """Objects and relationships whose JSON closed since the last call.

        Both end in ``}``: without a new one since the last call nothing can have closed.
        """
        self.spans.release_before(self.parse_pos)
        new_brace = self.data.find(b"}", self.scanned) >= 0
        self.scanned = len(self.data)
        if not new_brace:
            return
        while True:
            rel_start = self.data.find(_RELATIONSHIPS_OPEN)
            if rel_start < 0 or self.parse_pos < rel_start:
                match = _OBJECT.search(self.data, self.parse_pos)
                if match is not None and (rel_start < 0 or match.start() < rel_start):
                    obj = parse_object(match)
                    conf = self.spans.confidence(*match.span(2))
                    self.result.objects.append(obj)
                    self.result.object_confidence.append(conf)
                    self.parse_pos = match.end()
                    yield DecodeEvent("object", {"object": obj, "confidence": conf}, self.index)
                    continue
                if rel_start < 0:
                    return
                self.parse_pos = rel_start + len(_RELATIONSHIPS_OPEN)
            match = _RELATIONSHIP.search(self.data, self.parse_pos)
            if match is None:
                return
            rel = parse_relationship(match)
            conf = self.spans.confidence(*match.span(2))
            self.result.relationships.append(rel)
            self.result.relationship_confidence.append(conf)
            self.parse_pos = match.end()
            yield DecodeEvent("relationship", {"relationship": rel, "confidence": conf}, self.index)


def _left_pad(embeds: Sequence[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """[B, T, H] prompts left-padded to the longest, and [B, T] bool: which slots are real."""
    longest = max(e.shape[0] for e in embeds)
    hidden = embeds[0].shape[1]
    out = embeds[0].new_zeros((len(embeds), longest, hidden))
    filled = torch.zeros((len(embeds), longest), dtype=torch.bool, device=embeds[0].device)
    for i, e in enumerate(embeds):
        out[i, longest - e.shape[0] :] = e
        filled[i, longest - e.shape[0] :] = True
    return out, filled


class HFForward:
    """The same interface as ``StaticKVDecoder`` over the HF forward and a ``DynamicCache``.

    For decoders the static cache does not reproduce (sliding-window layers, non-Qwen2 models)
    and for comparing against it.
    """

    def __init__(self, llm, batch: int) -> None:
        self.llm = llm
        self.batch = batch
        self.cache = DynamicCache()
        self.mask: torch.Tensor | None = None  # [B, slots] long, None while every slot is real
        self.length = 0

    def forward(self, positions, filled, input_ids=None, inputs_embeds=None, last=None) -> torch.Tensor:
        width = positions.shape[1]
        device = positions.device
        if filled is not None or self.mask is not None:
            step = torch.ones((self.batch, width), dtype=torch.long, device=device) if filled is None else filled.long()
            if self.mask is None:
                self.mask = torch.ones((self.batch, self.length), dtype=torch.long, device=device)
            self.mask = torch.cat([self.mask, step], dim=1)
            if bool(self.mask.all()):
                self.mask = None
        self.length += width
        # An all-ones mask is dropped: transformers then takes its causal fast path instead of
        # building a 4-D mask every step (a third of the step time for small models).
        logits = self.llm(
            input_ids=input_ids,
            inputs_embeds=inputs_embeds,
            attention_mask=self.mask,
            position_ids=positions,
            cache=self.cache,
            use_cache=True,
        ).logits
        if last is None:
            return logits[:, -1]
        return logits[torch.arange(self.batch, device=device), last]


def use_static_kv(llm) -> bool:
    """The static KV cache unless ``GRAPHWRIT3R_STATIC_KV=0`` or the model is not a plain Qwen2."""
    return os.environ.get("GRAPHWRIT3R_STATIC_KV", "1") != "0" and supports_static_kv(llm)


SMALL_DECODER_PARAMETERS = 20_000_000


def decode_threads(llm) -> int | None:
    """Intra-op threads for decoding on CPU, or None to leave torch's setting alone.

    ``GRAPHWRIT3R_DECODE_THREADS`` (0: leave alone) overrides. By default a small decoder on CPU
    decodes on one thread: its per-step matrices are too small to split, and on a loaded machine
    a second OpenMP thread waiting for a busy core made steps 20x slower (``bench/bench_decode.py``).
    """
    setting = os.environ.get("GRAPHWRIT3R_DECODE_THREADS")
    if setting is not None:
        return int(setting) or None
    weight = llm.get_input_embeddings().weight
    if weight.device.type != "cpu":
        return None
    return 1 if sum(p.numel() for p in llm.parameters()) < SMALL_DECODER_PARAMETERS else None


class _StepInputs:
    """Token ids, positions and fill masks of the step forwards, in buffers reused every step."""

    def __init__(self, batch: int, pad_token_id: int, width: int = 64) -> None:
        self.batch = batch
        self.pad = pad_token_id
        self._allocate(width)

    def _allocate(self, width: int) -> None:
        self.ids = np.empty((self.batch, width), dtype=np.int64)
        self.positions = np.empty((self.batch, width), dtype=np.int64)
        self.filled = np.empty((self.batch, width), dtype=bool)
        self.ramp = np.arange(width, dtype=np.int64)

    def fill(self, feeds: list[list[int]], next_position: np.ndarray) -> tuple[int, bool]:
        """Write ``feeds`` (row i's tokens) left-aligned; returns the width and whether every row is full."""
        width = max(len(f) for f in feeds)
        if width > self.ids.shape[1]:
            self._allocate(2 * width)
        self.positions[:, :width] = next_position[:, None] + self.ramp[:width]
        full = True
        for i, f in enumerate(feeds):
            n = len(f)
            self.ids[i, :n] = f
            if n < width:
                full = False
                self.ids[i, n:width] = self.pad
            self.filled[i, :n] = True
            self.filled[i, n:width] = False
        return width, full

    def tensors(self, width: int, full: bool, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        ids = torch.from_numpy(self.ids[:, :width]).to(device)
        positions = torch.from_numpy(self.positions[:, :width]).to(device)
        filled = None if full else torch.from_numpy(self.filled[:, :width]).to(device)
        return ids, positions, filled


@torch.inference_mode()
def decode(
    llm,
    gtok: GrammarTokenizer,
    requests: Sequence[DecodeRequest],
    *,
    pad_token_id: int,
    should_stop: Callable[[], bool] | None = None,
    progress_every: int = 16,
    static_kv: bool | None = None,
) -> Iterator[DecodeEvent | tuple[int, DecodeResult]]:
    """Decode all requests together; yields events, and ``(index, DecodeResult)`` as each scene ends.

    ``static_kv``: the preallocated KV cache (``model/generation/static_kv.py``) or the HF forward; None
    picks by ``use_static_kv``. Runs on ``decode_threads(llm)`` threads, restored when it ends.
    """
    threads = decode_threads(llm)
    before = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        yield from _decode(llm, gtok, requests, pad_token_id, should_stop, progress_every, static_kv)
    finally:
        torch.set_num_threads(before)


def _prefill(forward: StaticKVDecoder | HFForward, prompts: list[torch.Tensor],
             start: torch.Tensor | None = None) -> tuple[torch.Tensor, np.ndarray]:
    """Feed the left-padded ``prompts`` (row i from position ``start[i]``, 0 when None): last logits, next positions."""
    inputs, filled = _left_pad(prompts)
    positions = (filled.long().cumsum(1) - 1).clamp(min=0)
    if start is not None:
        positions = positions + start[:, None]
    next_position = filled.sum(1).cpu().numpy() + (0 if start is None else start.cpu().numpy())
    return forward.forward(positions, None if bool(filled.all()) else filled, inputs_embeds=inputs), next_position


def _static_prefill(forward: StaticKVDecoder, requests: Sequence[DecodeRequest], prompts: list[torch.Tensor],
                    states: list[_SceneState]) -> tuple[torch.Tensor, np.ndarray]:
    """The prefill on the static cache: a row whose prompt starts with an earlier pass's (``prompt_kv``)
    feeds only the rest; rows that asked keep their prompt's keys and values for a later pass."""
    earlier = [r.prompt_kv if r.prompt_kv is not None and r.prompt_kv.prefixes(p) else None
               for r, p in zip(requests, prompts, strict=True)]
    if any(e is not None for e in earlier):
        start = forward.write_prompts(earlier)
        rests = [p if e is None else p[e.length :] for e, p in zip(earlier, prompts, strict=True)]
        result = _prefill(forward, rests, start)
    else:
        result = _prefill(forward, prompts)
    for row, (request, state) in enumerate(zip(requests, states, strict=True)):
        if request.keep_prompt_kv and earlier[row] is None:
            state.result.prompt_kv = forward.prompt_kv(row, prompts[row])
    return result


def _decode(llm, gtok, requests, pad_token_id, should_stop, progress_every, static_kv):
    states = [_SceneState(i, r, gtok) for i, r in enumerate(requests)]
    if should_stop is not None and should_stop():  # compiling big grammars and the prefill take a while too
        raise GenerationCancelled("generation cancelled")
    batch = len(states)
    embed = llm.get_input_embeddings()
    device = embed.weight.device
    prompts = [r.prompt_embeds.to(device=device, dtype=embed.weight.dtype) for r in requests]
    if static_kv is None:
        static_kv = use_static_kv(llm)
    if static_kv:
        budget = max(min(r.options.max_new_tokens, 1024) for r in requests)
        forward = StaticKVDecoder(llm, batch, max(p.shape[0] for p in prompts) + budget + 64)
        last_logits, next_position = _static_prefill(forward, requests, prompts, states)
    else:
        forward = HFForward(llm, batch)
        last_logits, next_position = _prefill(forward, prompts)
    masks = MaskBuffers(batch, gtok)
    steps = _StepInputs(batch, pad_token_id)
    reported = [0] * batch
    while True:
        if should_stop is not None and should_stop():
            raise GenerationCancelled("generation cancelled")
        feeds: list[list[int]] = []
        logits = last_logits.float().cpu().numpy()
        for i, state in enumerate(states):
            if state.finished:
                feeds.append([])
                continue
            tokens = state.forced_tokens()
            if not tokens and not state.finished:
                if state.result.tokens >= state.options.max_new_tokens:
                    state.finished = True
                    state.result.stop_reason = "max_new_tokens"
                else:
                    tokens = [state.sample(logits[i], masks)]
                    tokens += state.forced_tokens()
            feeds.append(tokens)
            yield from state.closed_elements()
            if state.result.tokens - reported[i] >= progress_every or (state.finished and reported[i] != state.result.tokens):
                reported[i] = state.result.tokens
                yield DecodeEvent("progress", {"tokens": state.result.tokens}, i)
            if state.finished:
                state.result.text = state.data.decode("utf-8", errors="replace")
                yield (i, state.result)
        if all(s.finished for s in states) or not any(feeds):
            break  # the tokens that closed the last scene need no forward
        width, full = steps.fill(feeds, next_position)
        lengths = np.fromiter((len(f) for f in feeds), dtype=np.int64, count=batch)
        next_position += lengths
        ids, step_positions, step_filled = steps.tensors(width, full, device)
        last = None if full else torch.from_numpy((lengths - 1).clip(min=0)).to(device)
        last_logits = forward.forward(step_positions, step_filled, input_ids=ids, last=last)
