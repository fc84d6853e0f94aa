import pytest
import torch

from graphwrit3r.model.encoders import (
    EncoderConfig,
    EncoderInputError,
    SonataEncoder,
    build_point_encoder,
    build_splat_encoder,
)


@pytest.fixture
def encoder() -> SonataEncoder:
    torch.manual_seed(0)
    return build_point_encoder("tiny").eval()


def run(enc, grid, feat, batch=None):
    with torch.no_grad():
        return enc(grid_coord=grid, feat=feat, batch=batch)


def test_output_contract(encoder, voxels):
    feat = torch.randn(len(voxels), 6)
    out = run(encoder, voxels, feat)
    k = len(torch.unique(voxels // 16, dim=0))
    assert out.tokens.shape == (k, encoder.out_channels) == (k, 32)
    assert out.grid_coord.dtype == torch.long and out.batch.dtype == torch.long
    assert torch.equal(out.grid_coord, torch.unique(voxels // 16, dim=0))  # unique sorts lexicographically
    assert torch.equal(out.grid_coord[out.voxel_to_token], voxels // 16)
    assert len(out.pooling_inverse) == 4


def test_output_does_not_depend_on_row_order(encoder, voxels):
    feat = torch.randn(len(voxels), 6)
    perm = torch.randperm(len(voxels))
    a = run(encoder, voxels, feat)
    b = run(encoder, voxels[perm], feat[perm])
    assert torch.equal(a.grid_coord, b.grid_coord)
    torch.testing.assert_close(a.tokens, b.tokens, atol=1e-5, rtol=1e-5)
    assert torch.equal(a.voxel_to_token[perm], b.voxel_to_token)


def test_batch_of_two_equals_two_runs_apart(encoder, voxels):
    other = voxels[: len(voxels) // 2] * 2 + 3  # different extent, so a different Hilbert depth
    fa, fb = torch.randn(len(voxels), 6), torch.randn(len(other), 6)
    a, b = run(encoder, voxels, fa), run(encoder, other, fb)
    batch = torch.cat([torch.ones(len(voxels)), torch.zeros(len(other))]).long()  # scene 1 given first
    both = run(encoder, torch.cat([voxels, other]), torch.cat([fa, fb]), batch)
    assert torch.equal(both.batch, torch.cat([torch.zeros(len(b.tokens)), torch.ones(len(a.tokens))]).long())
    torch.testing.assert_close(both.tokens[both.batch == 0], b.tokens, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(both.tokens[both.batch == 1], a.tokens, atol=1e-5, rtol=1e-5)
    assert torch.equal(both.grid_coord[both.batch == 1], a.grid_coord)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_tiny_scenes(encoder, n):
    grid = torch.arange(n).unsqueeze(1).repeat(1, 3) * 7
    out = run(encoder, grid, torch.randn(n, 6))
    assert out.tokens.shape[0] == len(torch.unique(grid // 16, dim=0))
    assert bool(torch.isfinite(out.tokens).all())


def test_extreme_coordinates_and_float64_features(encoder):
    grid = torch.tensor([[65534, 65534, 65534], [65533, 65534, 65534], [0, 0, 0]])
    out = run(encoder, grid, torch.randn(3, 6, dtype=torch.float64), torch.tensor([4095, 4095, 0]))
    assert out.tokens.dtype == torch.float32 and bool(torch.isfinite(out.tokens).all())
    assert out.grid_coord.tolist() == [[0, 0, 0], [4095, 4095, 4095]] and out.batch.tolist() == [0, 4095]


def test_many_scenes_with_a_gap_in_scene_indices(encoder, voxels):
    grid = torch.cat([voxels[:40], voxels[:3], voxels[:300]])
    batch = torch.cat([torch.zeros(40), torch.full((3,), 2), torch.full((300,), 3)]).long()
    out = run(encoder, grid, torch.randn(len(grid), 6), batch)
    assert set(out.batch.tolist()) == {0, 2, 3}


def test_deterministic_and_bf16_autocast(encoder, voxels):
    feat = torch.randn(len(voxels), 6)
    a, b = run(encoder, voxels, feat), run(encoder, voxels, feat)
    assert torch.equal(a.tokens, b.tokens)
    with torch.autocast("cpu", dtype=torch.bfloat16), torch.no_grad():
        c = encoder(voxels, feat)
    assert c.tokens.dtype == torch.bfloat16
    assert float((c.tokens.float() - a.tokens).abs().mean()) < 0.1 * float(a.tokens.abs().mean())


def test_bfloat16_weights_and_inputs(encoder, voxels):
    ref = run(encoder, voxels, torch.randn(len(voxels), 6))
    enc16 = build_point_encoder("tiny").to(torch.bfloat16).eval()
    out = run(enc16, voxels, torch.randn(len(voxels), 6, dtype=torch.bfloat16))
    assert out.tokens.dtype == torch.bfloat16 and bool(torch.isfinite(out.tokens).all())
    assert torch.equal(out.grid_coord, ref.grid_coord)


def test_backward_reaches_every_parameter(voxels):
    torch.manual_seed(0)
    enc = build_splat_encoder("tiny")
    out = enc(voxels, torch.randn(len(voxels), 11))
    out.tokens.square().mean().backward()
    missing = [n for n, p in enc.named_parameters() if p.grad is None or not bool(p.grad.abs().sum() > 0)]
    assert missing == []


def test_splat_and_point_encoders_emit_the_same_cells(voxels):
    p = run(build_point_encoder("tiny"), voxels, torch.randn(len(voxels), 6))
    s = run(build_splat_encoder("tiny"), voxels, torch.randn(len(voxels), 11))
    assert torch.equal(p.grid_coord, s.grid_coord) and torch.equal(p.batch, s.batch)


def test_explicit_order_perms_change_block_orders(voxels):
    cfg = EncoderConfig(enc_depths=(2, 1, 1, 1, 1), order=("z", "hilbert"))
    torch.manual_seed(0)
    enc = SonataEncoder(cfg).eval()
    feat = torch.randn(len(voxels), 6)
    with torch.no_grad():
        base = enc(voxels, feat, order_perms=[[0, 1]] * 5, trace=True)
        swapped = enc(voxels, feat, order_perms=[[1, 0]] * 4, trace=True)  # stage 0 keeps the identity
    t0, t1 = base.trace, swapped.trace
    assert torch.equal(t0["s0_serialized_order"], t1["s0_serialized_order"])
    assert torch.equal(t0["s1_serialized_order"], t1["s1_serialized_order"].flip(0))
    assert not torch.allclose(base.tokens, swapped.tokens)


@pytest.mark.parametrize(
    ("kwargs", "code"),
    [
        ({"grid_coord": torch.zeros(0, 3, dtype=torch.long), "feat": torch.zeros(0, 6)}, "empty_input"),
        ({"grid_coord": torch.zeros(4, 3), "feat": torch.zeros(4, 6)}, "bad_grid_dtype"),
        ({"grid_coord": torch.zeros(4, 2, dtype=torch.long), "feat": torch.zeros(4, 6)}, "bad_grid_shape"),
        ({"grid_coord": torch.zeros(4, 3, dtype=torch.long), "feat": torch.zeros(4, 5)}, "bad_feature_shape"),
        ({"grid_coord": -torch.ones(1, 3, dtype=torch.long), "feat": torch.zeros(1, 6)}, "grid_out_of_range"),
        ({"grid_coord": torch.full((1, 3), 65535), "feat": torch.zeros(1, 6)}, "grid_out_of_range"),
        ({"grid_coord": torch.zeros(1, 3, dtype=torch.long), "feat": torch.full((1, 6), float("nan"))},
         "non_finite_features"),
        ({"grid_coord": torch.zeros(2, 3, dtype=torch.long), "feat": torch.zeros(2, 6)}, "duplicate_voxels"),
        ({"grid_coord": torch.zeros(1, 3, dtype=torch.long), "feat": torch.zeros(1, 6),
          "batch": torch.tensor([-1])}, "bad_batch"),
        ({"grid_coord": torch.zeros(1, 3, dtype=torch.long), "feat": torch.zeros(1, 6),
          "order_perms": [[0, 0]] * 5}, "bad_order_perms"),
    ],
)
def test_bad_input_raises_typed_error(encoder, kwargs, code):
    with pytest.raises(EncoderInputError) as err:
        encoder(**kwargs)
    assert err.value.code == code
    assert err.value.to_dict()["error"]["code"] == code


def test_voxel_limit_is_enforced():
    enc = SonataEncoder(EncoderConfig(max_voxels=10))
    with pytest.raises(EncoderInputError) as err:
        enc(torch.arange(11).unsqueeze(1).repeat(1, 3), torch.zeros(11, 6))
    assert err.value.code == "too_many_voxels"


def test_default_orders_rotate_per_stage_when_configured(voxels):
    from graphwrit3r.model.encoders.serialization import serialization_codes, serialization_depth

    enc = build_point_encoder("tiny").eval()  # order z, z-trans, hilbert, hilbert-trans; rotated
    out = run_traced(enc, voxels)
    for s, first in enumerate(("z", "z-trans", "hilbert", "hilbert-trans", "z")):
        grid = voxels if s == 0 else out.trace[f"s{s}_grid_coord"]
        batch = torch.zeros(len(grid), dtype=torch.long)
        expected = serialization_codes(grid, batch, (first,), serialization_depth(grid))[0]
        assert torch.equal(out.trace[f"s{s}_serialized_code"][0], expected)
    fixed = SonataEncoder(EncoderConfig(order=("z", "hilbert")))
    assert fixed._stage_perms(None) == [(0, 1)] * 5


def run_traced(enc, grid):
    with torch.no_grad():
        return enc(grid, torch.randn(len(grid), enc.in_channels), trace=True)


def test_accelerator_conv_path_gives_the_same_tokens(encoder, voxels, monkeypatch):
    """The per-tap path (used off CPU) run end to end on CPU must agree with the fused CPU path."""
    from graphwrit3r.model.encoders.sparse_conv import SubMConv3d

    feat = torch.randn(len(voxels), 6)
    fused = run(encoder, voxels, feat)
    monkeypatch.setattr(SubMConv3d, "_add_neighbours_fused", staticmethod(SubMConv3d._add_neighbours_per_tap))
    per_tap = run(encoder, voxels, feat)
    torch.testing.assert_close(per_tap.tokens, fused.tokens, atol=1e-5, rtol=1e-5)


def test_coord_is_carried_and_averaged_like_sonata(encoder, voxels):
    coord = voxels.double() * 0.025 + 0.01
    out = run_with_coord(encoder, voxels, coord)
    # Sonata averages child means stage by stage; rebuild that with the recorded pooling maps
    expected = coord
    for cluster in out.pooling_inverse:
        m = int(cluster.max()) + 1
        expected = torch.zeros(m, 3, dtype=expected.dtype).index_add_(0, cluster, expected) / torch.bincount(
            cluster, minlength=m
        ).unsqueeze(1)
    torch.testing.assert_close(out.coord.double(), expected, atol=1e-5, rtol=0)
    cells = torch.div(out.coord, 0.025 * 16, rounding_mode="floor").long()
    assert torch.equal(cells, out.grid_coord)  # every token's mean lies inside its cell
    flat = SonataEncoder(EncoderConfig(enc_depths=(1,), enc_channels=(8,), enc_num_head=(1,), enc_patch_size=(4,),
                                       stride=(), num_bins=64)).eval()
    single = run_with_coord(flat, voxels[:50].flip(0), coord[:50].flip(0))  # no pooling: rows get sorted
    torch.testing.assert_close(single.coord.double(), coord[:50], atol=1e-6, rtol=0)
    assert torch.equal(single.grid_coord, voxels[:50])
    assert run(encoder, voxels, torch.randn(len(voxels), 6)).coord is None


def run_with_coord(enc, grid, coord):
    with torch.no_grad():
        return enc(grid, torch.randn(len(grid), enc.in_channels), coord=coord)


def test_fine_cells_are_the_penultimate_stage_and_name_their_parent_token(encoder, voxels):
    feat = torch.randn(len(voxels), 6)
    with torch.no_grad():
        plain = encoder(grid_coord=voxels, feat=feat)
        out = encoder(grid_coord=voxels, feat=feat, fine=True, trace=True)
    fine = out.fine
    assert plain.fine is None
    torch.testing.assert_close(out.tokens, plain.tokens)  # asking for fine cells changes nothing else
    assert torch.equal(fine.grid_coord, torch.unique(voxels // 8, dim=0))
    assert torch.equal(fine.grid_coord[fine.voxel_to_cell], voxels // 8)
    assert torch.equal(out.grid_coord[fine.parent], fine.grid_coord // 2)
    assert torch.equal(fine.parent[fine.voxel_to_cell], out.voxel_to_token)
    last = encoder.config.num_stages - 1
    torch.testing.assert_close(fine.feat, out.trace[f"s{last - 1}_out"])
    assert fine.feat.shape[1] == encoder.config.enc_channels[-2]


def test_fine_cells_need_two_stages(voxels):
    one_stage = EncoderConfig.from_dict(
        build_point_encoder("tiny").config.to_dict()
        | {"enc_depths": (1,), "enc_channels": (32,), "enc_num_head": (2,), "enc_patch_size": (64,), "stride": ()}
    )
    with pytest.raises(EncoderInputError) as err:
        SonataEncoder(one_stage)(grid_coord=voxels, feat=torch.randn(len(voxels), 6), fine=True)
    assert err.value.code == "no_fine_stage"
