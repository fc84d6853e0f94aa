"""A decode-time forward of a HF ``Qwen2ForCausalLM`` over a preallocated (static) KV cache.

Why not the HF forward: on a small model every step is dominated by per-call Python, not by
arithmetic (the bundled 4-layer model spends most of a step building masks, position
embeddings and growing the ``DynamicCache`` by concatenation). Here the keys and values are
written in place into buffers allocated once, the rotary table is computed once, the causal
mask is a view of one precomputed matrix, and the layers are called as plain tensor ops on the
HF modules' own weights, so the logits are the HF model's (``tests/model/generation/test_static_kv.py``).
The weights are taken out of the modules once per decoder (``_LayerWeights``): calling
``nn.Linear`` modules cost a fifth of a small model's step in ``Module.__call__`` alone.

Rows of a batch share one write position: every forward appends ``width`` slots to every row,
and slots a row did not fill (left padding, a shorter feed) are masked out as keys.

A pass whose prompt starts with an earlier pass's prompt (the relationships pass: the scan prompt,
then the kept objects) starts from that prompt's keys and values (``PromptKV``) instead of
computing them again: the keys are stored after the rotary embedding, at the positions they had.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
import torch.nn.functional as F
from transformers import Qwen2ForCausalLM


def supports_static_kv(llm) -> bool:
    """Whether ``StaticKVDecoder`` reproduces this model's forward (plain Qwen2: no sliding window)."""
    if not isinstance(llm, Qwen2ForCausalLM):
        return False
    config = llm.config
    layer_types = getattr(config, "layer_types", None) or []
    return "sliding_attention" not in layer_types and not getattr(llm.model, "has_sliding_layers", False)


@dataclass(frozen=True)
class PromptKV:
    """One row's prompt as the cache holds it: its embeddings and, per layer, its keys and values.

    ``embeds`` [P, H] lets a later pass check that its prompt really starts with this one.
    """

    embeds: torch.Tensor
    keys: torch.Tensor  # [layers, kv_heads, P, head_dim], rotary applied at positions 0..P-1
    values: torch.Tensor

    @property
    def length(self) -> int:
        return self.embeds.shape[0]

    def prefixes(self, prompt: torch.Tensor) -> bool:
        """Whether ``prompt`` [T, H] starts with this prompt and has at least one token after it."""
        return prompt.shape[0] > self.length and torch.equal(prompt[: self.length], self.embeds.to(prompt))


class _LayerWeights(NamedTuple):
    """One decoder layer's tensors and callables, read from its HF modules (no copies)."""

    input_norm: torch.Tensor
    input_eps: float
    q: torch.Tensor
    q_bias: torch.Tensor | None
    k: torch.Tensor
    k_bias: torch.Tensor | None
    v: torch.Tensor
    v_bias: torch.Tensor | None
    o: torch.Tensor
    o_bias: torch.Tensor | None
    scaling: float
    post_norm: torch.Tensor
    post_eps: float
    gate: torch.Tensor
    up: torch.Tensor
    down: torch.Tensor
    act: object


def _layer_weights(layer) -> _LayerWeights:
    attn, mlp = layer.self_attn, layer.mlp
    return _LayerWeights(
        layer.input_layernorm.weight, layer.input_layernorm.variance_epsilon,
        attn.q_proj.weight, attn.q_proj.bias, attn.k_proj.weight, attn.k_proj.bias,
        attn.v_proj.weight, attn.v_proj.bias, attn.o_proj.weight, attn.o_proj.bias, attn.scaling,
        layer.post_attention_layernorm.weight, layer.post_attention_layernorm.variance_epsilon,
        mlp.gate_proj.weight, mlp.up_proj.weight, mlp.down_proj.weight, mlp.act_fn,
    )


class StaticKVDecoder:
    """Prefill and step forwards of one batch of ``batch`` rows, up to ``capacity`` cache slots (grows when full)."""

    def __init__(self, llm: Qwen2ForCausalLM, batch: int, capacity: int) -> None:
        if not supports_static_kv(llm):
            raise ValueError("the static KV cache supports plain Qwen2 decoders only")
        config = llm.config
        self.llm = llm
        self.layers = [_layer_weights(layer) for layer in llm.model.layers]
        self.final_norm = (llm.model.norm.weight, llm.model.norm.variance_epsilon)
        self.lm_head = (llm.lm_head.weight, llm.lm_head.bias)
        self.embed = llm.get_input_embeddings()
        self.batch = batch
        weight = self.embed.weight
        self.device = weight.device
        self.dtype = weight.dtype
        self.heads = config.num_attention_heads
        self.kv_heads = config.num_key_value_heads
        self.head_dim = getattr(config, "head_dim", None) or config.hidden_size // config.num_attention_heads
        self.eps = config.rms_norm_eps
        self.length = 0  # slots written, shared by all rows
        self.all_valid = True  # no padding slot written yet: steps need no key mask
        self.capacity = 0
        self._allocate(max(capacity, 1))

    def _allocate(self, capacity: int) -> None:
        """(Re)allocate the cache, key-validity and rotary buffers for ``capacity`` slots, keeping what is written."""
        shape = (len(self.layers), self.batch, self.kv_heads, capacity, self.head_dim)
        keys = torch.zeros(shape, dtype=self.dtype, device=self.device)
        values = torch.zeros(shape, dtype=self.dtype, device=self.device)
        valid = torch.zeros((self.batch, capacity), dtype=torch.bool, device=self.device)
        if self.capacity:
            keys[:, :, :, : self.length] = self.keys[:, :, :, : self.length]
            values[:, :, :, : self.length] = self.values[:, :, :, : self.length]
            valid[:, : self.length] = self.valid[:, : self.length]
        self.keys, self.values, self.valid = keys, values, valid
        self.causal = torch.ones((capacity, capacity), dtype=torch.bool, device=self.device).tril()
        positions = torch.arange(capacity, device=self.device)[None]
        # The model's own rotary module, so every rope variant it supports is reproduced.
        cos, sin = self.llm.model.rotary_emb(self.keys[0, 0], positions)
        self.cos, self.sin = cos[0], sin[0]
        self.capacity = capacity

    def _reserve(self, width: int) -> None:
        if self.length + width > self.capacity:
            self._allocate(max(2 * self.capacity, self.length + width))

    def prompt_kv(self, row: int, embeds: torch.Tensor) -> PromptKV:
        """Row ``row``'s prompt ``embeds`` [P, H], prefilled as the last P slots written (left padding), copied out."""
        start = self.length - embeds.shape[0]
        keys = self.keys[:, row, :, start : self.length].clone()
        values = self.values[:, row, :, start : self.length].clone()
        return PromptKV(embeds, keys, values)

    def write_prompts(self, prompts: list[PromptKV | None]) -> torch.Tensor:
        """Start an empty cache from each row's earlier prompt (None: none), right-aligned as a left-padded prefill.

        Returns [batch] long: each row's next position (its prompt length).
        """
        if self.length:
            raise RuntimeError("prompts are written into an empty cache only")
        lengths = [0 if p is None else p.length for p in prompts]
        longest = max(lengths)
        self._reserve(longest)
        for row, prompt in enumerate(prompts):
            if prompt is not None:
                start = longest - prompt.length
                self.keys[:, row, :, start:longest] = prompt.keys
                self.values[:, row, :, start:longest] = prompt.values
                self.valid[row, start:longest] = True
        self.length = longest
        self.all_valid = all(n == longest for n in lengths)
        return torch.tensor(lengths, dtype=torch.long, device=self.device)

    def forward(
        self,
        positions: torch.Tensor,
        filled: torch.Tensor | None,
        input_ids: torch.Tensor | None = None,
        inputs_embeds: torch.Tensor | None = None,
        last: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Logits [batch, vocab] at column ``last`` of each row (the last column when None).

        ``positions`` [batch, width]: rotary positions; ``filled`` [batch, width] bool: which
        slots hold real tokens (None: all of them, the fast path without a padding mask).
        """
        hidden = self.embed(input_ids) if inputs_embeds is None else inputs_embeds.to(self.dtype)
        width = hidden.shape[1]
        self._reserve(width)
        start, end = self.length, self.length + width
        mask = self._mask(start, end, filled)
        cos = self.cos[positions].unsqueeze(1)
        sin = self.sin[positions].unsqueeze(1)
        for index, layer in enumerate(self.layers):
            hidden = self._layer(layer, index, hidden, cos, sin, start, end, mask)
        self.length = end
        hidden = hidden[:, -1] if last is None else hidden[torch.arange(self.batch, device=self.device), last]
        hidden = self._norm(hidden, *self.final_norm)
        return F.linear(hidden, *self.lm_head)

    def _mask(self, start: int, end: int, filled: torch.Tensor | None) -> torch.Tensor | None:
        if filled is None:
            self.valid[:, start:end] = True
        else:
            self.valid[:, start:end] = filled
            self.all_valid = self.all_valid and bool(filled.all())
        if self.all_valid:
            if end - start == 1:
                return None  # one new token sees every slot
            return self.causal[start:end, :end]
        mask = self.valid[:, None, None, :end] & self.causal[start:end, :end]
        # A padding slot sees itself, so no query row is fully masked (which would give NaN).
        diagonal = torch.arange(end - start, device=self.device)
        mask[:, :, diagonal, start + diagonal] = True
        return mask

    def _norm(self, hidden: torch.Tensor, weight: torch.Tensor, eps: float) -> torch.Tensor:
        if hidden.dtype == torch.float32:  # HF's RMSNorm in one op (it computes in float32 anyway)
            return F.rms_norm(hidden, (hidden.shape[-1],), weight, eps)
        normed = F.rms_norm(hidden.float(), (hidden.shape[-1],), eps=eps)
        return weight * normed.to(hidden.dtype)

    def _layer(self, w: _LayerWeights, index: int, hidden, cos, sin, start: int, end: int, mask) -> torch.Tensor:
        batch, width, _ = hidden.shape
        x = self._norm(hidden, w.input_norm, w.input_eps)
        q = F.linear(x, w.q, w.q_bias).view(batch, width, self.heads, self.head_dim).transpose(1, 2)
        k = F.linear(x, w.k, w.k_bias).view(batch, width, self.kv_heads, self.head_dim).transpose(1, 2)
        v = F.linear(x, w.v, w.v_bias).view(batch, width, self.kv_heads, self.head_dim).transpose(1, 2)
        q = q * cos + _rotate_half(q) * sin
        self.keys[index, :, :, start:end] = k * cos + _rotate_half(k) * sin
        self.values[index, :, :, start:end] = v
        out = F.scaled_dot_product_attention(
            q,
            self.keys[index, :, :, :end],
            self.values[index, :, :, :end],
            attn_mask=mask,
            scale=w.scaling,
            enable_gqa=self.heads != self.kv_heads,
        )
        hidden = hidden + F.linear(out.transpose(1, 2).reshape(batch, width, -1), w.o, w.o_bias)
        x = self._norm(hidden, w.post_norm, w.post_eps)
        return hidden + F.linear(w.act(F.linear(x, w.gate)) * F.linear(x, w.up), w.down)


def _rotate_half(x: torch.Tensor) -> torch.Tensor:
    half = x.shape[-1] // 2
    return torch.cat((-x[..., half:], x[..., :half]), dim=-1)
