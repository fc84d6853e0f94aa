import pytest
import torch
import torch.nn.functional as F

from graphwrit3r.model.encoders.errors import EncoderInputError
from graphwrit3r.model.encoders.sparse_conv import NON_CENTRE_TAPS, SubMConv3d, build_neighbour_table


def dense_reference(conv: SubMConv3d, grid: torch.Tensor, feat: torch.Tensor) -> torch.Tensor:
    """conv3d on a dense volume (zeros at empty cells), read back at the occupied cells."""
    size = (grid.max(0).values + 1).tolist()
    volume = torch.zeros(1, feat.shape[1], *size, dtype=feat.dtype)
    volume[0, :, grid[:, 0], grid[:, 1], grid[:, 2]] = feat.T
    weight = conv.weight.permute(0, 4, 1, 2, 3)  # [out, kx, ky, kz, in] -> [out, in, kx, ky, kz]
    out = F.conv3d(volume, weight, conv.bias, padding=1)
    return out[0, :, grid[:, 0], grid[:, 1], grid[:, 2]].T


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_dense_conv3d(seed):
    g = torch.Generator().manual_seed(seed)
    grid = torch.unique(torch.randint(0, 12, (700, 3), generator=g), dim=0)
    grid = grid[torch.randperm(len(grid), generator=g)]  # arbitrary row order
    feat = torch.randn(len(grid), 5, generator=g)
    conv = SubMConv3d(5, 7)
    out = conv(feat, build_neighbour_table(grid, torch.zeros(len(grid), dtype=torch.long)))
    torch.testing.assert_close(out, dense_reference(conv, grid, feat), atol=1e-5, rtol=1e-5)


def test_weight_layout_is_axis_sensitive():
    """A single off-centre tap must read the neighbour at +dx along x only (layout [out, kx, ky, kz, in])."""
    grid = torch.tensor([[1, 1, 1], [2, 1, 1], [1, 2, 1], [1, 1, 2]])
    feat = torch.tensor([[1.0], [10.0], [100.0], [1000.0]])
    conv = SubMConv3d(1, 1)
    with torch.no_grad():
        conv.weight.zero_()
        conv.bias.zero_()
        conv.weight[0, 2, 1, 1, 0] = 1.0  # tap (dx, dy, dz) = (+1, 0, 0)
    out = conv(feat, build_neighbour_table(grid, torch.zeros(4, dtype=torch.long)))
    assert out[:, 0].tolist() == [10.0, 0.0, 0.0, 0.0]


def test_scenes_do_not_see_each_other():
    grid = torch.tensor([[3, 3, 3], [3, 3, 4], [3, 3, 3], [3, 3, 4]])
    batch = torch.tensor([0, 0, 1, 1])
    table = build_neighbour_table(grid, batch)
    for out_rows, in_rows in table.pairs:
        assert torch.equal(batch[out_rows], batch[in_rows])
    assert table.num_pairs == 4 + 4  # self taps + one neighbour each way per scene


def test_neighbour_pairs_are_symmetric_and_unique_per_tap(voxels):
    table = build_neighbour_table(voxels, torch.zeros(len(voxels), dtype=torch.long))
    for (dx, dy, dz), (out_rows, in_rows) in zip(NON_CENTRE_TAPS, table.pairs, strict=True):
        assert out_rows.unique().numel() == out_rows.numel()
        torch.testing.assert_close(voxels[in_rows] - voxels[out_rows], torch.tensor([[dx, dy, dz]]).expand(len(out_rows), 3))
        mirror = NON_CENTRE_TAPS.index((-dx, -dy, -dz))
        assert torch.equal(torch.sort(table.pairs[mirror][1]).values, torch.sort(out_rows).values)


def test_duplicate_voxels_raise_typed_error():
    grid = torch.tensor([[0, 0, 0], [0, 0, 0]])
    with pytest.raises(EncoderInputError) as err:
        build_neighbour_table(grid, torch.zeros(2, dtype=torch.long))
    assert err.value.code == "duplicate_voxels"


def test_single_voxel_and_gradients():
    grid = torch.tensor([[0, 0, 0]])
    feat = torch.randn(1, 4, requires_grad=True)
    conv = SubMConv3d(4, 4)
    out = conv(feat, build_neighbour_table(grid, torch.zeros(1, dtype=torch.long)))
    torch.testing.assert_close(out, feat @ conv.weight[:, 1, 1, 1, :].T + conv.bias)
    out.sum().backward()
    assert conv.weight.grad is not None and feat.grad is not None
    assert float(conv.weight.grad[:, 0, 0, 0, :].abs().sum()) == 0.0  # absent neighbours get no gradient


@pytest.mark.parametrize(("dense_cells", "fused_elements"), [(1 << 23, 0), (0, 1 << 24)])
def test_all_neighbour_table_strategies_agree(voxels, monkeypatch, dense_cells, fused_elements):
    import graphwrit3r.model.encoders.sparse_conv as sc

    batch = (torch.arange(len(voxels)) % 2).long()  # two interleaved scenes on the same cells
    fused = sc.build_neighbour_table(voxels, batch)  # dense volume, all taps at once
    monkeypatch.setattr(sc, "DENSE_LOOKUP_MAX_CELLS", dense_cells)
    monkeypatch.setattr(sc, "FUSED_LOOKUP_MAX_ELEMENTS", fused_elements)
    other = sc.build_neighbour_table(voxels, batch)
    for (o1, i1), (o2, i2) in zip(fused.pairs, other.pairs, strict=True):
        assert sorted(zip(o1.tolist(), i1.tolist(), strict=True)) == sorted(zip(o2.tolist(), i2.tolist(), strict=True))
    in_all, out_all, sizes = other.concatenated()
    assert sizes == fused.concatenated()[2] and len(in_all) == len(out_all) == sum(sizes)
    with pytest.raises(EncoderInputError):
        sc.build_neighbour_table(torch.zeros(2, 3, dtype=torch.long), torch.zeros(2, dtype=torch.long))


def test_fused_cpu_path_equals_per_tap_path(voxels):
    feat = torch.randn(len(voxels), 6, dtype=torch.float64)
    conv = SubMConv3d(6, 5).double()
    table = build_neighbour_table(voxels, torch.zeros(len(voxels), dtype=torch.long))
    taps = conv.weight.reshape(5, 27, 6).unbind(1)
    centre = torch.nn.functional.linear(feat, taps[13])
    fused = conv._add_neighbours_fused(centre.clone(), feat, taps, table)
    per_tap = conv._add_neighbours_per_tap(centre.clone(), feat, taps, table)
    torch.testing.assert_close(fused, per_tap, atol=1e-12, rtol=0)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_inference_path_writes_the_same_sums_as_the_autograd_path(voxels, dtype):
    """Without autograd the tap products go straight into one tensor; the sums must be bit-identical."""
    feat = torch.randn(len(voxels), 6, dtype=dtype)
    conv = SubMConv3d(6, 5).to(dtype)
    table = build_neighbour_table(voxels, torch.zeros(len(voxels), dtype=torch.long))
    with_grad = conv(feat, table)
    assert with_grad.requires_grad
    with torch.no_grad():
        without = conv(feat, table)
    assert not without.requires_grad
    assert torch.equal(without, with_grad.detach())
    with_grad.sum().backward()  # the autograd path still trains
    assert conv.weight.grad is not None and bool(conv.weight.grad.abs().sum() > 0)


def test_inference_under_bf16_autocast_matches_the_concatenating_path(voxels):
    feat = torch.randn(len(voxels), 6)
    conv = SubMConv3d(6, 5)
    table = build_neighbour_table(voxels, torch.zeros(len(voxels), dtype=torch.long))
    with torch.autocast("cpu", dtype=torch.bfloat16):
        with torch.no_grad():
            without = conv(feat, table)
        with_grad = conv(feat, table)
    assert torch.equal(without, with_grad.detach())
