"""The grammar tokenizer of the tiny writer, and a check that a grammar accepts a text, for the language tests."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def gtok(tiny_writer):
    return tiny_writer.grammar_tokenizer


def accepts(gtok, grammar: str, text: str) -> bool:
    """Whether ``grammar`` accepts ``text`` in full (every token consumed and the grammar in an accepting state)."""
    matcher = gtok.matcher(grammar)
    return bool(matcher.consume_tokens(gtok.hf.encode(text, add_special_tokens=False))) and matcher.is_accepting()
