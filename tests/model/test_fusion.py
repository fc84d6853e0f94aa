import torch

from graphwrit3r.model.fusion import CellTokens, fuse


def _cells(coords, values):
    return CellTokens(torch.tensor(coords, dtype=torch.long), torch.tensor(values, dtype=torch.float32))


def test_both_modalities_average_colocated_and_drop_the_rest():
    point = _cells([[0, 0, 0], [0, 0, 1], [2, 0, 0]], [[1.0], [2.0], [3.0]])
    splat = _cells([[0, 0, 1], [2, 0, 0], [5, 5, 5]], [[4.0], [5.0], [6.0]])
    fused = fuse(point, splat)
    assert fused.coords.tolist() == [[0, 0, 1], [2, 0, 0]]
    assert fused.tokens.flatten().tolist() == [3.0, 4.0]


def test_one_modality_passes_through_unchanged():
    point = _cells([[0, 0, 0], [1, 2, 3]], [[1.0], [2.0]])
    assert fuse(point, None) is point
    assert fuse(None, point) is point


def test_disjoint_voxels_leave_nothing():
    point = _cells([[0, 0, 0]], [[1.0]])
    splat = _cells([[9, 9, 9]], [[2.0]])
    fused = fuse(point, splat)
    assert fused.coords.shape == (0, 3) and fused.tokens.shape == (0, 1)


def test_fine_token_details_are_averaged_with_their_tokens():
    coords_a = torch.tensor([[0, 0, 0], [1, 0, 0]])
    coords_b = torch.tensor([[1, 0, 0], [2, 0, 0]])
    a = CellTokens(coords_a, torch.tensor([[1.0], [2.0]]), detail=torch.tensor([[10.0, 0.0], [20.0, 2.0]]))
    b = CellTokens(coords_b, torch.tensor([[4.0], [6.0]]), detail=torch.tensor([[40.0, 4.0], [60.0, 6.0]]))
    fused = fuse(a, b)
    assert fused.coords.tolist() == [[1, 0, 0]]
    assert fused.tokens.tolist() == [[3.0]]
    assert fused.detail.tolist() == [[30.0, 3.0]]
