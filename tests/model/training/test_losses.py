import math

import torch

from graphwrit3r.model.training.losses import (
    AlignmentWeights,
    cell_class_loss,
    cosine_loss,
    info_nce,
    mse_loss,
    token_alignment_alpha,
    token_alignment_loss,
)


def test_info_nce_matches_hand_computation():
    student = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    teacher = torch.tensor([[3.0, 0.0], [1.0, 1.0]])
    # normalised: s0=(1,0) s1=(0,1); t0=(1,0) t1=(1,1)/sqrt2
    c = 1 / math.sqrt(2)
    logits = [[1 / 0.07, c / 0.07], [0.0, c / 0.07]]
    expected = 0.5 * sum(
        -logits[i][i] + math.log(sum(math.exp(v) for v in logits[i])) for i in range(2)
    )
    assert math.isclose(float(info_nce(student, teacher, 0.07)), expected, rel_tol=1e-5)


def test_cosine_and_mse_match_hand_computation():
    student = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    teacher = torch.tensor([[3.0, 0.0], [1.0, 1.0]])
    assert math.isclose(float(cosine_loss(student, teacher)), ((1 - 1) + (1 - 1 / math.sqrt(2))) / 2, rel_tol=1e-6)
    assert math.isclose(float(mse_loss(student, teacher)), (4 + 0 + 1 + 1) / 4, rel_tol=1e-6)


def test_weighted_total_and_gradient_only_on_student():
    student = torch.tensor([[1.0, 0.5], [0.2, 2.0]], requires_grad=True)
    teacher = torch.tensor([[3.0, 0.1], [1.0, 1.0]], requires_grad=True)
    weights = AlignmentWeights(nce=0.5, cosine=2.0, mse=3.0)
    terms = token_alignment_loss(teacher, student, weights)
    expected = 0.5 * terms["nce"] + 2.0 * terms["cosine"] + 3.0 * terms["mse"]
    assert torch.allclose(terms["total"], expected)
    terms["total"].backward()
    assert student.grad is not None and student.grad.abs().sum() > 0
    assert teacher.grad is None  # the point (teacher) side is detached


def test_alpha_schedule_is_on_for_the_first_half_only():
    assert token_alignment_alpha(0, 100) == 0.25
    assert token_alignment_alpha(49, 100) == 0.25
    assert token_alignment_alpha(50, 100) == 0.0


def test_cell_class_loss_sums_classes_and_averages_cells():
    logits = torch.tensor([[0.0, 2.0], [-1.0, 0.5]])
    targets = torch.tensor([[1.0, 0.0], [0.0, 1.0]])

    def bce(x: float, y: float) -> float:
        p = 1 / (1 + math.exp(-x))
        return -(y * math.log(p) + (1 - y) * math.log(1 - p))

    expected = (bce(0.0, 1) + bce(2.0, 0) + bce(-1.0, 0) + bce(0.5, 1)) / 2
    assert math.isclose(float(cell_class_loss(logits, targets)), expected, rel_tol=1e-6)
