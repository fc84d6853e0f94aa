"""The static-KV forward against the HF forward it replaces, and the loop on both."""

from __future__ import annotations

import torch
from transformers import DynamicCache

from graphwrit3r.model.checkpoint.factory import new_model
from graphwrit3r.model.generation.decoding import DecodeRequest, decode
from graphwrit3r.model.generation.static_kv import StaticKVDecoder
from graphwrit3r.schemas import GenerateOptions


@torch.inference_mode()
def test_logits_match_hf_with_left_padding_uneven_feeds_and_cache_growth():
    model, _ = new_model("tiny", seed=0)
    llm = model.llm.eval()
    batch, hidden = 2, llm.config.hidden_size
    embeds = torch.randn(batch, 7, hidden)
    mask = torch.ones(batch, 7, dtype=torch.long)
    mask[1, :3] = 0
    positions = (mask.cumsum(1) - 1).clamp(min=0)
    cache = DynamicCache()
    expected = llm(inputs_embeds=embeds, attention_mask=mask, position_ids=positions, cache=cache, use_cache=True).logits
    static = StaticKVDecoder(llm, batch, capacity=4)  # smaller than the prompt: it must grow
    torch.testing.assert_close(static.forward(positions, mask.bool(), inputs_embeds=embeds), expected[:, -1])
    next_position = mask.sum(1)
    for width in (1, 3, 2, 1):
        ids = torch.randint(0, 100, (batch, width))
        filled = torch.ones(batch, width, dtype=torch.long)
        if width > 1:
            filled[0, -1] = 0  # row 0 fed one token fewer
        step = next_position[:, None] + torch.arange(width)[None]
        mask = torch.cat([mask, filled], 1)
        logits = llm(input_ids=ids, attention_mask=mask, position_ids=step, cache=cache, use_cache=True).logits
        last = filled.sum(1) - 1
        got = static.forward(step, filled.bool(), input_ids=ids, last=last)
        torch.testing.assert_close(got, logits[torch.arange(batch), last])
        next_position = next_position + filled.sum(1)


def test_loop_writes_the_same_text_on_both_forwards(tiny_writer):
    torch.manual_seed(0)
    prompt = torch.randn(12, tiny_writer.config.llm.hidden_size) * 0.5
    options = GenerateOptions(max_new_tokens=60)
    texts = {}
    for static in (True, False):
        items = decode(tiny_writer.model.llm, tiny_writer.grammar_tokenizer, [DecodeRequest(prompt, options)] * 2,
                       pad_token_id=tiny_writer.config.pad_token_id, static_kv=static)
        texts[static] = sorted(item[1].text for item in items if isinstance(item, tuple))
    assert texts[True] == texts[False] and texts[True][0]
