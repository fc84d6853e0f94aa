"""Fresh (untrained) models and their tokenizer, from named sizes.

Training starts here; tests use the ``tiny`` size, which builds in about a second.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import torch

from graphwrit3r.model.checkpoint.config import GraphWriterConfig, LLMConfig
from graphwrit3r.model.checkpoint.store import save_checkpoint
from graphwrit3r.model.encoders import encoder_config
from graphwrit3r.model.encoders.config import SPLAT_IN_CHANNELS
from graphwrit3r.model.language.tokenizer import POINT_END, POINT_START, bin_token_ids, build_tokenizer
from graphwrit3r.model.network import GraphWriterModel, sinusoidal_bin_codes
from graphwrit3r.schemas.vocab import object_classes_3dssg, predicates_3dssg

LLM_SIZES: dict[str, LLMConfig] = {
    "tiny": LLMConfig(hidden_size=64, intermediate_size=128, num_hidden_layers=2, num_attention_heads=4, num_key_value_heads=2),
    "default": LLMConfig(hidden_size=192, intermediate_size=576, num_hidden_layers=4, num_attention_heads=4, num_key_value_heads=2),
    # Qwen2.5-0.5B's shape (SpatialLM 1.1's LLM), for benchmarks and full-size training.
    "qwen2.5-0.5b": LLMConfig(
        hidden_size=896, intermediate_size=4864, num_hidden_layers=24, num_attention_heads=14, num_key_value_heads=2,
        max_position_embeddings=32768, rope_theta=1000000.0,
    ),
}

# The bundled model adds a sixth stage (tokens at 80 cm cells instead of 40 cm): the scan-token
# prefix is then about three times shorter, which is what makes CPU training affordable.
DEFAULT_MODEL_ENCODER = {
    "name": "default-s32",
    "enc_depths": (1, 1, 1, 1, 1, 1),
    "enc_channels": (24, 32, 48, 64, 96, 128),
    "enc_num_head": (1, 2, 2, 4, 4, 8),
    "enc_patch_size": (128,) * 6,
    "stride": (2, 2, 2, 2, 2),
}
ENCODER_FOR_SIZE: dict[str, str | dict] = {"tiny": "tiny", "default": DEFAULT_MODEL_ENCODER, "qwen2.5-0.5b": "spatiallm-1.1"}


def _encoder(size: str, in_channels: int | None = None):
    spec = ENCODER_FOR_SIZE[size]
    if isinstance(spec, dict):
        spec = encoder_config("default").to_dict() | spec
    return encoder_config(spec, in_channels=in_channels)


def default_words() -> list[str]:
    """Labels and predicates that get single tokens: the 3DSSG vocabularies."""
    return [w for w in object_classes_3dssg()] + [p for p in predicates_3dssg() if p != "none"]


def new_tokenizer():
    words = default_words()
    return build_tokenizer(words, corpus=words + [GraphWriterConfig().prompt])


def _init_bin_embeddings(model: GraphWriterModel, tokenizer) -> None:
    """Start the bin tokens as the smooth position code (``position code`` in ``model/network.py``)."""
    ids = bin_token_ids(tokenizer, model.config.bins.num_bins)
    if ids is None:
        return
    weight = model.llm.get_input_embeddings().weight
    with torch.no_grad():
        weight[torch.tensor(ids)] = sinusoidal_bin_codes(len(ids), weight.shape[1], float(weight.std()))


def new_model(size: str = "default", seed: int = 0, tokenizer=None, **config_overrides) -> tuple[GraphWriterModel, object]:
    """An untrained model of a named size and its tokenizer."""
    if size not in LLM_SIZES:
        raise ValueError(f"unknown model size {size!r}; known: {sorted(LLM_SIZES)}")
    tokenizer = tokenizer or new_tokenizer()
    vocab = tokenizer.get_vocab()
    point = _encoder(size)
    splat = _encoder(size, in_channels=SPLAT_IN_CHANNELS)
    config = GraphWriterConfig(
        point_encoder=point,
        splat_encoder=splat,
        llm=replace(LLM_SIZES[size], vocab_size=len(tokenizer)),
        eos_token_id=tokenizer.eos_token_id,
        pad_token_id=tokenizer.pad_token_id,
        point_start_token_id=vocab[POINT_START],
        point_end_token_id=vocab[POINT_END],
        trained_labels=list(object_classes_3dssg()),
        trained_predicates=[p for p in predicates_3dssg() if p != "none"],
        **({"normalize_tokens": True, "scan_position_code": True} | config_overrides),
    )
    torch.manual_seed(seed)
    model = GraphWriterModel(config)
    _init_bin_embeddings(model, tokenizer)
    return model, tokenizer


LIST_CONTINUERS = ("{", ",")  # the tokens that open an element or add the next one to a list


def make_random_checkpoint(directory: str | Path, seed: int = 0, endless: bool = False) -> Path:
    """Write a tiny random-weight checkpoint (about 1 s, a few MB) and return its directory.

    For tests of code that needs a real model (server, clients, evaluation): it decodes noise. A
    random model usually closes its lists within a few tokens; ``endless=True`` biases the (tied)
    embeddings so that, whenever the grammar allows it, greedy decoding opens another object or
    relationship: it then decodes until the options' limits, which is what tests of cancel,
    timeout and shutdown during a real decode need.
    """
    model, tokenizer = new_model("tiny", seed=seed, name="graphwrit3r-tiny-random", max_input_voxels=4000)
    if endless:
        embeddings = model.get_submodule("llm.model.embed_tokens").weight
        with torch.no_grad():
            # every input embedding has a large positive first component, so every final hidden
            # state does too; the continuers' larger one then gives them the largest logits
            embeddings[:, 0] = 1000.0
            for token in LIST_CONTINUERS:
                embeddings[tokenizer.convert_tokens_to_ids(token), 0] = 2000.0
    return save_checkpoint(model, tokenizer, directory)
