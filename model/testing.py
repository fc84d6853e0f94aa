"""Small real checkpoints for tests of code that needs a model (server, clients, evaluation)."""

from __future__ import annotations

from pathlib import Path

import torch

from graphwrit3r.model.checkpoint import save_checkpoint
from graphwrit3r.model.factory import new_model

LIST_CONTINUERS = ("{", ",")  # the tokens that open an element or add the next one to a list


def make_random_checkpoint(directory: str | Path, seed: int = 0, endless: bool = False) -> Path:
    """Write a tiny random-weight checkpoint (about 1 s, a few MB) and return its directory.

    A random model usually closes its lists within a few tokens. ``endless=True`` biases the
    (tied) embeddings so that, whenever the grammar allows it, greedy decoding opens another
    object or relationship: the model then decodes until the options' limits, which is what
    tests of cancel, timeout and shutdown during a real decode need.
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
