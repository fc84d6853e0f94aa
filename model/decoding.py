"""The decode loop: KV-cached Qwen2 steps under llguidance grammars, for one or many scenes.

Why our own loop instead of ``model.generate``: tokens the grammar forces (JSON keys, the next
object id, ...) are fed in the same forward as the sampled token that precedes them, so a scene
costs one forward per *choice*, not per token; the grammar switches to a relationship grammar
built from the decoded ids mid-stream; and every closed element is yielded at once.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import llguidance
import llguidance.hf
import numpy as np
import torch
from transformers import DynamicCache

from graphwrit3r.model.grammar import BinVocabulary, objects_grammar, relationships_grammar
from graphwrit3r.model.language import (
    OBJECT_PATTERN,
    RELATIONSHIP_PATTERN,
    RELATIONSHIPS_OPEN,
    parse_object,
    parse_relationship,
)
from graphwrit3r.schemas.decoder_language import BinnedObject, BinnedRelationship
from graphwrit3r.schemas.options import GenerateOptions

CLOSE_RESERVE_TOKENS = 100
_OBJECT = re.compile(OBJECT_PATTERN.pattern.encode())
_RELATIONSHIP = re.compile(RELATIONSHIP_PATTERN.pattern.encode())
_RELATIONSHIPS_OPEN = RELATIONSHIPS_OPEN.encode()  # worst-case tokens to finish an element and close the JSON


class GenerationCancelled(RuntimeError):
    """Raised when ``should_stop`` asked the decoder to stop."""


@dataclass
class DecodeEvent:
    """One thing that happened while decoding scene ``scene`` (index in the batch)."""

    type: str  # "stage" | "progress" | "object" | "relationship"
    data: dict
    scene: int = 0


@dataclass
class DecodeRequest:
    """What the loop needs for one scene: its prompt embeddings and options."""

    prompt_embeds: torch.Tensor  # [T, H]
    options: GenerateOptions
    given_objects: list[BinnedObject] | None = None  # relation-only mode: already in the prompt
    end_objects: Callable[[], bool] | None = None  # True: close the objects list after the current object


@dataclass
class DecodeResult:
    objects: list[BinnedObject] = field(default_factory=list)
    object_confidence: list[float] = field(default_factory=list)
    relationships: list[BinnedRelationship] = field(default_factory=list)
    relationship_confidence: list[float] = field(default_factory=list)
    tokens: int = 0
    text: str = ""
    stop_reason: str = ""


class GrammarTokenizer:
    """The llguidance view of a HF tokenizer plus the id sets the loop needs (built once per model)."""

    def __init__(self, hf_tokenizer, bins: BinVocabulary) -> None:
        self.hf = hf_tokenizer
        self.ll = llguidance.hf.from_tokenizer(hf_tokenizer)
        self.bins = bins
        self.vocab_size = self.ll.vocab_size
        # Bytes, not text: a multi-byte character may be split across byte-level tokens.
        self.token_bytes = [self.ll.decode_bytes([i]) for i in range(self.vocab_size)]
        self.closing_ids = torch.tensor(
            [i for i, b in enumerate(self.token_bytes) if b[:1] in (b"}", b"]") and b"{" not in b], dtype=torch.long
        )

    def matcher(self, grammar: str) -> llguidance.LLMatcher:
        matcher = llguidance.LLMatcher(self.ll, llguidance.LLMatcher.grammar_from_lark(grammar), log_level=0)
        if matcher.is_error():
            raise ValueError(f"invalid grammar: {matcher.get_error()}")
        return matcher


def _unpack_mask(bitmask: bytes, vocab: int) -> torch.Tensor:
    bits = np.unpackbits(np.frombuffer(bitmask, dtype=np.uint8), bitorder="little")[:vocab]
    return torch.from_numpy(bits.astype(bool))


class _SceneState:
    """Grammar, text and parse position of one scene being decoded."""

    def __init__(self, index: int, request: DecodeRequest, gtok: GrammarTokenizer) -> None:
        self.index = index
        self.request = request
        self.options = request.options
        self.gtok = gtok
        self.result = DecodeResult()
        self.data = bytearray()
        self.spans: list[tuple[int, int, float]] = []
        self.parse_pos = 0
        self.finished = False
        self.generator: torch.Generator | None = None
        if self.options.temperature > 0:
            self.generator = torch.Generator().manual_seed(self.options.seed if self.options.seed is not None else 0)
        if request.given_objects is not None:
            self.phase = 2
            self.result.objects = list(request.given_objects)
            self.result.object_confidence = [1.0] * len(request.given_objects)
            self.data += b'],"relationships":['  # relationships are parsed from here on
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
        """Consume and return every token the grammar forces now (switching phase when due)."""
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
        return forced

    def allowed(self) -> torch.Tensor:
        mask = _unpack_mask(self.matcher.compute_bitmask(), self.gtok.vocab_size)
        if self.closing and len(self.gtok.closing_ids):
            closers = torch.zeros_like(mask)
            closers[self.gtok.closing_ids] = mask[self.gtok.closing_ids]
            if closers.any():
                mask = closers
        return mask

    def sample(self, logits: torch.Tensor) -> int:
        mask = self.allowed()
        if not mask.any():
            raise RuntimeError("grammar allows no token")
        logits = logits.float()[: mask.numel()]
        if logits.numel() < mask.numel():
            mask = mask[: logits.numel()]
        logits = logits.masked_fill(~mask, float("-inf"))
        if self.options.temperature > 0:
            logits = logits / self.options.temperature
        logprobs = torch.log_softmax(logits, dim=-1)
        if self.options.temperature <= 0:
            token = int(torch.argmax(logprobs))
        else:
            probs = logprobs.exp()
            if self.options.top_p < 1.0:
                sorted_probs, order = torch.sort(probs, descending=True)
                keep = torch.cumsum(sorted_probs, 0) - sorted_probs < self.options.top_p
                keep[0] = True
                probs = torch.zeros_like(probs).scatter(0, order[keep], sorted_probs[keep])
            token = int(torch.multinomial(probs, 1, generator=self.generator))
        if not self.matcher.consume_token(token):
            raise RuntimeError(f"grammar rejected a token it allowed: {self.matcher.get_error()}")
        self._append(token, float(logprobs[token]))
        return token

    def _append(self, token: int, logprob: float) -> None:
        start = len(self.data)
        self.data += self.gtok.token_bytes[token] if token < len(self.gtok.token_bytes) else b""
        self.spans.append((start, len(self.data), logprob))
        self.result.tokens += 1

    def _span_confidence(self, start: int, end: int) -> float:
        total = sum(lp for s, e, lp in self.spans if s < end and e > start)
        return float(math.exp(total))

    def closed_elements(self) -> Iterator[DecodeEvent]:
        """Objects and relationships whose JSON closed since the last call."""
        while True:
            rel_start = self.data.find(_RELATIONSHIPS_OPEN)
            if rel_start < 0 or self.parse_pos < rel_start:
                match = _OBJECT.search(self.data, self.parse_pos)
                if match is not None and (rel_start < 0 or match.start() < rel_start):
                    obj = parse_object(match)
                    conf = self._span_confidence(*match.span(2))
                    self.result.objects.append(obj)
                    self.result.object_confidence.append(conf)
                    self.parse_pos = match.end()
                    yield DecodeEvent("object", {"object": obj.model_dump(), "confidence": conf}, self.index)
                    continue
                if rel_start < 0:
                    return
                self.parse_pos = rel_start + len(_RELATIONSHIPS_OPEN)
            match = _RELATIONSHIP.search(self.data, self.parse_pos)
            if match is None:
                return
            rel = parse_relationship(match)
            conf = self._span_confidence(*match.span(2))
            self.result.relationships.append(rel)
            self.result.relationship_confidence.append(conf)
            self.parse_pos = match.end()
            yield DecodeEvent("relationship", {"relationship": rel.model_dump(), "confidence": conf}, self.index)


def _mask_or_none(mask: torch.Tensor) -> torch.Tensor | None:
    return None if bool(mask.all()) else mask


def _left_pad(embeds: Sequence[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    longest = max(e.shape[0] for e in embeds)
    hidden = embeds[0].shape[1]
    out = embeds[0].new_zeros((len(embeds), longest, hidden))
    mask = torch.zeros((len(embeds), longest), dtype=torch.long, device=embeds[0].device)
    for i, e in enumerate(embeds):
        out[i, longest - e.shape[0] :] = e
        mask[i, longest - e.shape[0] :] = 1
    return out, mask


@torch.inference_mode()
def decode(
    llm,
    gtok: GrammarTokenizer,
    requests: Sequence[DecodeRequest],
    *,
    pad_token_id: int,
    should_stop: Callable[[], bool] | None = None,
    progress_every: int = 16,
) -> Iterator[DecodeEvent | tuple[int, DecodeResult]]:
    """Decode all requests together; yields events, and ``(index, DecodeResult)`` as each scene ends."""
    states = [_SceneState(i, r, gtok) for i, r in enumerate(requests)]
    embed = llm.get_input_embeddings()
    device = embed.weight.device
    inputs, mask = _left_pad([r.prompt_embeds.to(device=device, dtype=embed.weight.dtype) for r in requests])
    positions = (mask.cumsum(1) - 1).clamp(min=0)
    next_position = mask.sum(1)
    cache = DynamicCache()
    # An all-ones mask is dropped: transformers then takes its causal fast path instead of
    # building a 4-D mask every step (a third of the step time for small models).
    out = llm(inputs_embeds=inputs, attention_mask=_mask_or_none(mask), position_ids=positions, cache=cache, use_cache=True)
    last_logits = out.logits[:, -1, :]
    reported = [0] * len(states)
    while True:
        if should_stop is not None and should_stop():
            raise GenerationCancelled("generation cancelled")
        feeds: list[list[int]] = []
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
                    tokens = [state.sample(last_logits[i])]
                    tokens += state.forced_tokens()
            feeds.append(tokens)
            yield from state.closed_elements()
            if state.result.tokens - reported[i] >= progress_every or (state.finished and reported[i] != state.result.tokens):
                reported[i] = state.result.tokens
                yield DecodeEvent("progress", {"tokens": state.result.tokens}, i)
            if state.finished:
                state.result.text = state.data.decode("utf-8", errors="replace")
                yield (i, state.result)
        width = max(len(f) for f in feeds)
        if width == 0 or all(s.finished for s in states):
            break  # the tokens that closed the last scene need no forward
        ids = torch.full((len(states), width), pad_token_id, dtype=torch.long)
        step_mask = torch.zeros((len(states), width), dtype=torch.long)
        for i, f in enumerate(feeds):
            ids[i, : len(f)] = torch.tensor(f, dtype=torch.long)
            step_mask[i, : len(f)] = 1
        step_pos = next_position.cpu()[:, None] + torch.arange(width)[None, :]
        lengths = step_mask.sum(1)
        next_position = next_position + lengths.to(next_position.device)
        mask = torch.cat([mask, step_mask.to(device)], dim=1)
        out = llm(
            input_ids=ids.to(device),
            attention_mask=_mask_or_none(mask),
            position_ids=step_pos.to(device),
            cache=cache,
            use_cache=True,
        )
        gather = (lengths - 1).clamp(min=0).to(device)
        last_logits = out.logits[torch.arange(len(states), device=device), gather, :]
