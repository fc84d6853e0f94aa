"""Training: the paper's losses on an endless stream of procedural scenes."""

from graphwrit3r.model.training.config import TrainConfig
from graphwrit3r.model.training.losses import info_nce, token_alignment_loss
from graphwrit3r.model.training.trainer import Trainer

__all__ = ["TrainConfig", "Trainer", "token_alignment_loss", "info_nce"]
