"""The GraphWrit3R model, folder by folder in pipeline order.

``io`` reads a scan; ``preprocess`` finds up, the walls and the grid and voxelizes it; ``encoders``
turn voxels into cell tokens; ``network`` fuses both modalities, projects them and holds the Qwen2
decoder; ``language`` is the binned JSON the decoder writes (codec, grammar, tokenizer, prompt);
``generation`` runs the constrained decode loop and merges repeated objects; ``grounding`` checks
each object against the scan; ``graph_writer`` runs these steps in order (the public API).
``checkpoint`` saves and loads models. Apart from the inference path: ``query`` (plain-words search
over graphs), ``training``, ``synth`` (generated rooms) and ``evaluation``.

The public names are imported lazily so that ``graphwrit3r.model.io`` (and ``graphwrit3r
inspect``) do not pay for importing torch and transformers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from graphwrit3r.model.generation.decoding import DecodeEvent, GenerationCancelled
    from graphwrit3r.model.graph_writer import GraphWriter

_LAZY = {
    "DecodeEvent": "graphwrit3r.model.generation.decoding",
    "GenerationCancelled": "graphwrit3r.model.generation.decoding",
    "GraphWriter": "graphwrit3r.model.graph_writer",
}

__all__ = ["DecodeEvent", "GenerationCancelled", "GraphWriter"]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'graphwrit3r.model' has no attribute {name!r}")
