"""A decode-time forward of a HF ``Qwen2ForCausalLM`` over a preallocated (static) KV cache.

Why not the HF forward: on a small model every step is dominated by per-call Python, not by
arithmetic (the bundled 4-layer model spends most of a step building masks, position
embeddings and growing the ``DynamicCache`` by concatenation). Here the keys and values are
written in place into buffers allocated once, the rotary table is computed once, the causal
mask is a view of one precomputed matrix, and the layers are called as plain tensor ops on the
HF modules' own weights, so the logits are the HF model's (``tests/model/generation/test_static_kv.py``).

Rows of a batch share one write position: every forward appends ``width`` slots to every row,
and slots a row did not fill (left padding, a shorter feed) are masked out as keys.
"""

from __future__ import annotations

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


class StaticKVDecoder:
    """Prefill and step forwards of one batch of ``batch`` rows, up to ``capacity`` cache slots (grows when full)."""

    def __init__(self, llm: Qwen2ForCausalLM, batch: int, capacity: int) -> None:
        if not supports_static_kv(llm):
            raise ValueError("the static KV cache supports plain Qwen2 decoders only")
        config = llm.config
        self.llm = llm
        self.layers = list(llm.model.layers)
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
        hidden = self._norm(hidden, self.llm.model.norm)
        return self.llm.lm_head(hidden)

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

    def _norm(self, hidden: torch.Tensor, norm) -> torch.Tensor:
        normed = F.rms_norm(hidden.float(), (hidden.shape[-1],), eps=norm.variance_epsilon)
        return norm.weight * normed.to(hidden.dtype)

    def _layer(self, layer, index: int, hidden, cos, sin, start: int, end: int, mask) -> torch.Tensor:
        attn = layer.self_attn
        batch, width, _ = hidden.shape
        x = self._norm(hidden, layer.input_layernorm)
        q = attn.q_proj(x).view(batch, width, self.heads, self.head_dim).transpose(1, 2)
        k = attn.k_proj(x).view(batch, width, self.kv_heads, self.head_dim).transpose(1, 2)
        v = attn.v_proj(x).view(batch, width, self.kv_heads, self.head_dim).transpose(1, 2)
        q = q * cos + _rotate_half(q) * sin
        self.keys[index, :, :, start:end] = k * cos + _rotate_half(k) * sin
        self.values[index, :, :, start:end] = v
        out = F.scaled_dot_product_attention(
            q,
            self.keys[index, :, :, :end],
            self.values[index, :, :, :end],
            attn_mask=mask,
            scale=attn.scaling,
            enable_gqa=self.heads != self.kv_heads,
        )
        hidden = hidden + attn.o_proj(out.transpose(1, 2).reshape(batch, width, -1))
        mlp = layer.mlp
        x = self._norm(hidden, layer.post_attention_layernorm)
        return hidden + mlp.down_proj(mlp.act_fn(mlp.gate_proj(x)) * mlp.up_proj(x))


def _rotate_half(x: torch.Tensor) -> torch.Tensor:
    half = x.shape[-1] // 2
    return torch.cat((-x[..., half:], x[..., :half]), dim=-1)
