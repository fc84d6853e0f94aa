"""A pass that starts from an earlier pass's prompt keys and values writes what a full prefill writes."""

from __future__ import annotations

import pytest
import torch

from graphwrit3r.model.checkpoint.factory import new_model
from graphwrit3r.model.generation.decoding import DecodeRequest, decode
from graphwrit3r.model.generation.static_kv import PromptKV, StaticKVDecoder
from graphwrit3r.schemas import BinnedObject, GenerateOptions
from graphwrit3r.schemas.options import RelationPass
from tests.model.conftest import random_room

VOLATILE = {"id", "created_at", "timings_ms"}  # a graph's own id and time, and how long it took


def _prefill(decoder: StaticKVDecoder, prompts: list[torch.Tensor], start: list[int] | None = None) -> torch.Tensor:
    """Left-padded prefill of ``prompts`` (row i from position ``start[i]``): last logits."""
    longest = max(p.shape[0] for p in prompts)
    embeds = torch.zeros(len(prompts), longest, prompts[0].shape[1])
    filled = torch.zeros(len(prompts), longest, dtype=torch.bool)
    for i, p in enumerate(prompts):
        embeds[i, longest - p.shape[0]:] = p
        filled[i, longest - p.shape[0]:] = True
    positions = (filled.long().cumsum(1) - 1).clamp(min=0) + torch.tensor(start or [0] * len(prompts))[:, None]
    return decoder.forward(positions, None if bool(filled.all()) else filled, inputs_embeds=embeds)


@torch.inference_mode()
def test_logits_from_a_stored_prompt_match_a_full_prefill_and_the_steps_after_it():
    model, _ = new_model("tiny", seed=0)
    llm = model.llm.eval()
    hidden = llm.config.hidden_size
    first = [torch.randn(9, hidden), torch.randn(5, hidden)]
    second = [torch.cat([first[0], torch.randn(4, hidden)]), torch.randn(6, hidden)]  # row 1 has no earlier prompt

    earlier = StaticKVDecoder(llm, 2, capacity=32)
    _prefill(earlier, first)
    stored = earlier.prompt_kv(0, first[0])
    assert stored.length == 9 and stored.keys.shape[2] == 9 and stored.prefixes(second[0])
    assert not stored.prefixes(first[0]) and not stored.prefixes(second[1])  # nothing after it / another prompt

    reference = StaticKVDecoder(llm, 2, capacity=32)
    expected = _prefill(reference, second)
    reused = StaticKVDecoder(llm, 2, capacity=4)  # smaller than the prompts: it must grow
    start = reused.write_prompts([stored, None])
    assert start.tolist() == [9, 0] and not reused.all_valid
    got = _prefill(reused, [second[0][9:], second[1]], start.tolist())
    torch.testing.assert_close(got, expected)
    next_position = torch.tensor([13, 6])
    for width in (1, 3):
        ids = torch.randint(0, 100, (2, width))
        step = next_position[:, None] + torch.arange(width)[None]
        torch.testing.assert_close(reused.forward(step, None, input_ids=ids), reference.forward(step, None, input_ids=ids))
        next_position = next_position + width


def test_write_prompts_needs_an_empty_cache():
    model, _ = new_model("tiny", seed=0)
    decoder = StaticKVDecoder(model.llm.eval(), 1, capacity=8)
    with torch.inference_mode():
        _prefill(decoder, [torch.randn(3, model.llm.config.hidden_size)])
        stored = decoder.prompt_kv(0, torch.randn(3, model.llm.config.hidden_size))
    with pytest.raises(RuntimeError, match="empty cache"):
        decoder.write_prompts([stored])


def _results(tiny_writer, requests: list[DecodeRequest], static_kv: bool = True) -> list:
    items = decode(tiny_writer.model.llm, tiny_writer.grammar_tokenizer, requests,
                   pad_token_id=tiny_writer.config.pad_token_id, static_kv=static_kv)
    return [r for _, r in sorted((item for item in items if isinstance(item, tuple)), key=lambda item: item[0])]


def test_the_relationships_pass_writes_the_same_tokens_from_the_kept_prompt(tiny_writer):
    torch.manual_seed(0)
    hidden = tiny_writer.config.llm.hidden_size
    scans = [torch.randn(12, hidden) * 0.5, torch.randn(7, hidden) * 0.5]
    objects_pass = GenerateOptions(max_new_tokens=40, max_relationships=0)
    first = _results(tiny_writer, [DecodeRequest(s, objects_pass, keep_prompt_kv=True) for s in scans])
    assert [r.prompt_kv.length for r in first] == [12, 7]
    assert not any(r.prompt_kv for r in _results(tiny_writer, [DecodeRequest(scans[0], objects_pass)]))
    assert _results(tiny_writer, [DecodeRequest(scans[0], objects_pass, keep_prompt_kv=True)], static_kv=False)[0].prompt_kv is None

    given = [BinnedObject(id=0, label="chair", center=(10, 20, 5), size=(8, 8, 9), yaw=0),
             BinnedObject(id=1, label="table", center=(30, 20, 4), size=(16, 9, 8), yaw=3)]
    relate = GenerateOptions(max_new_tokens=120, max_relationships=4, predicates=["next to", "left"])
    prompts = [torch.cat([scans[0], torch.randn(6, hidden) * 0.5]), torch.cat([scans[1], torch.randn(9, hidden) * 0.5])]
    full = _results(tiny_writer, [DecodeRequest(p, relate, given) for p in prompts])
    reused = _results(tiny_writer, [DecodeRequest(p, relate, given, prompt_kv=r.prompt_kv) for p, r in zip(prompts, first, strict=True)])
    mixed = _results(tiny_writer, [DecodeRequest(prompts[0], relate, given, prompt_kv=first[0].prompt_kv),
                                   DecodeRequest(prompts[1], relate, given)])
    wrong = _results(tiny_writer, [DecodeRequest(prompts[1], relate, given, prompt_kv=first[0].prompt_kv)])  # not its prefix
    assert [r.text for r in reused] == [r.text for r in full] == [r.text for r in mixed]
    confidences = [c for r in full for c in r.relationship_confidence]
    assert [c for r in reused for c in r.relationship_confidence] == pytest.approx(confidences) and confidences
    assert wrong[0].text == full[1].text


def test_the_writer_graph_is_the_same_with_and_without_the_kept_prompt(tiny_writer, monkeypatch):
    seeds = (15, 25, 22, 0)  # rooms where the tiny random model writes two or more objects, and one where it does not
    options = [GenerateOptions(min_evidence=None, temperature=0.7, seed=seed, max_objects=6, max_relationships=6,
                               max_new_tokens=600, labels=["chair", "table"], predicates=["next to"], merge_iou=0.0)
               for seed in seeds]
    rooms = [random_room(seed, n=300) for seed in seeds]
    requests = [{"point_cloud": c, "options": o} for c, o in zip(rooms, options, strict=True)]
    written = []
    write_prompts = StaticKVDecoder.write_prompts
    monkeypatch.setattr(StaticKVDecoder, "write_prompts", lambda self, prompts: written.append(len(prompts)) or write_prompts(self, prompts))
    reused = tiny_writer.generate_batch(requests)
    assert written, "the relationships pass started from the kept prompt"
    monkeypatch.setattr(PromptKV, "prefixes", lambda self, prompt: False)  # every pass prefills its whole prompt
    full = tiny_writer.generate_batch(requests)
    assert sum("relate" in g.timings_ms for g in full) >= 2 and any(g.relationships for g in full)
    for a, b in zip(reused, full, strict=True):
        assert a.model_dump(exclude=VOLATILE) == b.model_dump(exclude=VOLATILE)
    assert options[0].relation_pass is RelationPass.SEPARATE
