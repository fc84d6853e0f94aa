"""The default model's tokenizer: byte-level BPE plus single tokens for every bin and JSON piece.

Decode time follows tokens per scene, so every bin integer 0..1279, every fixed JSON piece of
the output language and every trained label/predicate is one token, while any other string is
still spelled byte by byte. The emitted text is identical to what a plain byte-level tokenizer
would produce; only the number of steps shrinks.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from tokenizers import AddedToken, Tokenizer, decoders, models, pre_tokenizers
from tokenizers.trainers import BpeTrainer
from transformers import PreTrainedTokenizerFast

from graphwrit3r.schemas.decoder_language import LANGUAGE, NUM_BINS, Language

EOS_TOKEN = "<|endoftext|>"
POINT_START = "<|point_start|>"
POINT_END = "<|point_end|>"
SPECIAL_TOKENS = (EOS_TOKEN, POINT_START, POINT_END, "<|im_start|>", "<|im_end|>")

# Fixed pieces of the compact output language, from its table (schemas/decoder_language.py).
JSON_PIECES = LANGUAGE.token_pieces()


def build_tokenizer(
    words: Iterable[str], corpus: Iterable[str] = (), bpe_vocab_size: int = 600, language: Language = LANGUAGE
) -> PreTrainedTokenizerFast:
    """Build the tokenizer from scratch: byte-level BPE trained on ``corpus``, plus atomic pieces.

    ``words`` (labels and predicates) become single tokens; bins 0..NUM_BINS-1 and the JSON
    pieces too. Digits 0..9 already exist as byte tokens and keep their ids.
    """
    tokenizer = Tokenizer(models.BPE())
    tokenizer.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    tokenizer.decoder = decoders.ByteLevel()
    trainer = BpeTrainer(
        vocab_size=bpe_vocab_size,
        initial_alphabet=pre_tokenizers.ByteLevel.alphabet(),
        special_tokens=list(SPECIAL_TOKENS),
        show_progress=False,
    )
    tokenizer.train_from_iterator(list(corpus) or ["scene"], trainer)
    pieces = list(language.token_pieces()) + [str(i) for i in range(NUM_BINS)] + sorted(set(words))
    tokenizer.add_tokens([AddedToken(p, normalized=False) for p in pieces])
    return PreTrainedTokenizerFast(
        tokenizer_object=tokenizer,
        eos_token=EOS_TOKEN,
        pad_token=EOS_TOKEN,
        additional_special_tokens=[t for t in SPECIAL_TOKENS if t != EOS_TOKEN],
    )


def load_tokenizer(directory: str | Path) -> PreTrainedTokenizerFast:
    """Load a tokenizer saved next to a checkpoint, without touching the network."""
    tokenizer = PreTrainedTokenizerFast.from_pretrained(str(directory), local_files_only=True)
    if tokenizer.pad_token_id is None:
        tokenizer.pad_token = tokenizer.eos_token
    return tokenizer


def single_token_ids(tokenizer: PreTrainedTokenizerFast, texts: Iterable[str]) -> list[int] | None:
    """Token id of each text when every text is exactly one token, else None.

    The texts are encoded in one batch by the Rust backend when it has no truncation or padding
    set (what ``encode`` would switch off per call): a model load checks all 1,280 bins, and one
    ``encode`` per bin is a third of a second of cold start.
    """
    vocab = tokenizer.get_vocab()
    texts = list(texts)
    if any(vocab.get(text) is None for text in texts):
        return None
    ids = [vocab[text] for text in texts]
    if [[token_id] for token_id in ids] != _encoded(tokenizer, texts):
        return None
    return ids


def _encoded(tokenizer: PreTrainedTokenizerFast, texts: list[str]) -> list[list[int]]:
    """Token ids of each text without special tokens, as ``tokenizer.encode`` gives them."""
    backend = getattr(tokenizer, "backend_tokenizer", None)
    if backend is None or backend.truncation is not None or backend.padding is not None:
        return [tokenizer.encode(text, add_special_tokens=False) for text in texts]
    return [encoding.ids for encoding in backend.encode_batch(texts, add_special_tokens=False)]


def bin_token_ids(tokenizer: PreTrainedTokenizerFast, num_bins: int = NUM_BINS) -> list[int] | None:
    """Token id of each bin integer 0..num_bins-1, or None when bins take several tokens."""
    return single_token_ids(tokenizer, (str(i) for i in range(num_bins)))
