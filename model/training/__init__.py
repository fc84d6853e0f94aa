"""Training: the paper's losses on an endless stream of procedural scenes.

The public names are imported lazily so that ``graphwrit3r train --help`` and the config
module do not pay for importing torch and transformers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from graphwrit3r.model.training.config import TrainConfig
    from graphwrit3r.model.training.losses import info_nce, token_alignment_loss
    from graphwrit3r.model.training.trainer import Trainer

_LAZY = {
    "TrainConfig": "graphwrit3r.model.training.config",
    "info_nce": "graphwrit3r.model.training.losses",
    "token_alignment_loss": "graphwrit3r.model.training.losses",
    "Trainer": "graphwrit3r.model.training.trainer",
}

__all__ = ["TrainConfig", "Trainer", "token_alignment_loss", "info_nce"]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'graphwrit3r.model.training' has no attribute {name!r}")
