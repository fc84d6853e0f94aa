"""The paper's losses: next-token cross-entropy plus per-voxel point↔splat alignment.

Alignment pulls each splat token towards the point token of the same cell. The point side is
detached, so its gradient reaches only the splat encoder: the point encoder (Sonata-style) is
the teacher, the splat encoder (Chorus-style) the student.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F


@dataclass(frozen=True)
class AlignmentWeights:
    nce: float = 1.0
    cosine: float = 1.0
    mse: float = 1.0
    temperature: float = 0.07


def info_nce(student: torch.Tensor, teacher: torch.Tensor, temperature: float = 0.07) -> torch.Tensor:
    """Cross-entropy of each student token picking its own cell among all teacher tokens."""
    s = F.normalize(student.float(), dim=-1)
    t = F.normalize(teacher.float(), dim=-1)
    logits = s @ t.T / temperature
    return F.cross_entropy(logits, torch.arange(s.shape[0], device=s.device))


def cosine_loss(student: torch.Tensor, teacher: torch.Tensor) -> torch.Tensor:
    """Mean (1 - cosine similarity) over co-located pairs."""
    return (1.0 - F.cosine_similarity(student.float(), teacher.float(), dim=-1)).mean()


def mse_loss(student: torch.Tensor, teacher: torch.Tensor) -> torch.Tensor:
    return F.mse_loss(student.float(), teacher.float())


def token_alignment_loss(
    point_tokens: torch.Tensor, splat_tokens: torch.Tensor, weights: AlignmentWeights = AlignmentWeights()
) -> dict[str, torch.Tensor]:
    """The weighted alignment terms for one scene's co-located token pairs (point side detached)."""
    teacher = point_tokens.detach()
    terms = {
        "nce": info_nce(splat_tokens, teacher, weights.temperature),
        "cosine": cosine_loss(splat_tokens, teacher),
        "mse": mse_loss(splat_tokens, teacher),
    }
    terms["total"] = weights.nce * terms["nce"] + weights.cosine * terms["cosine"] + weights.mse * terms["mse"]
    return terms


def token_alignment_alpha(step: int, total_steps: int, alpha: float = 0.25) -> float:
    """α for the first half of training, 0 after (the paper's schedule)."""
    return alpha if step < total_steps // 2 else 0.0


def cell_class_loss(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy of every (cell, class), summed over classes and averaged over cells.

    Summed over classes so a cell's one rare label (a door among 160 classes) weighs as much as
    a whole cell would under a softmax, instead of 1/160 of it.
    """
    per_entry = F.binary_cross_entropy_with_logits(logits.float(), targets.float(), reduction="none")
    return per_entry.sum(dim=1).mean()
