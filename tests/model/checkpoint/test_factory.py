"""Fresh models: token normalisation on, bin embeddings started as a smooth code."""

from __future__ import annotations

import torch

from graphwrit3r.model.checkpoint.factory import new_model
from graphwrit3r.model.checkpoint.store import load_checkpoint, save_checkpoint
from graphwrit3r.model.language.tokenizer import bin_token_ids
from graphwrit3r.model.network import sinusoidal_bin_codes
from graphwrit3r.model.preprocess.scene import prepare_scene

from ..conftest import random_room, splats_from


def test_bin_codes_make_near_bins_more_alike_than_far_ones():
    codes = sinusoidal_bin_codes(1280, 64, std=0.02)
    assert codes.shape == (1280, 64)
    assert abs(float(codes.std()) - 0.02) < 1e-4
    sim = codes @ codes[600]
    assert int(sim.argmax()) == 600
    assert sim[601] > sim[610] > sim[700] and sim[599] > sim[590] > sim[500]
    assert len({tuple(row.tolist()) for row in codes}) == 1280  # every bin distinct


def test_new_model_starts_its_bin_tokens_from_the_code():
    model, tokenizer = new_model("tiny", seed=0)
    ids = bin_token_ids(tokenizer)
    weight = model.llm.get_input_embeddings().weight.detach()
    code = sinusoidal_bin_codes(len(ids), weight.shape[1], float(weight.std()))
    # the table's std is read after the bins were written, so compare directions, not values
    rows = weight[torch.tensor(ids)]
    cosine = torch.nn.functional.cosine_similarity(rows, code, dim=1)
    assert float(cosine.min()) > 0.999
    assert torch.equal(model.llm.lm_head.weight, weight)  # tied: the output side starts smooth too


def test_new_model_normalises_each_modality_before_fusion():
    model, _ = new_model("tiny", seed=0)
    assert model.config.normalize_tokens
    with torch.no_grad():
        model.point_backbone.input_proj.bias.fill_(500.0)  # the offset that once swamped the tokens
        cloud = random_room(0)
        scene = prepare_scene(cloud, splats_from(cloud), cell_size=0.025, max_voxels=2000, seed=0)
        encoded = model.encode([scene])[0]
    for cells in (encoded.point, encoded.splat):
        assert torch.allclose(cells.tokens.mean(dim=1), torch.zeros(len(cells.tokens)), atol=1e-4)
        assert float(cells.tokens.abs().max()) < 50


def test_token_norms_survive_a_checkpoint_round_trip(tmp_path):
    model, tokenizer = new_model("tiny", seed=0)
    with torch.no_grad():
        model.splat_token_norm.weight.mul_(3.0)
    save_checkpoint(model, tokenizer, tmp_path / "ckpt")
    loaded, _ = load_checkpoint(tmp_path / "ckpt", device="cpu", dtype="float32")
    assert loaded.config.normalize_tokens
    assert torch.equal(loaded.splat_token_norm.weight, model.splat_token_norm.weight)


def test_normalisation_can_be_off_for_spatiallm_layouts():
    model, _ = new_model("tiny", seed=0, normalize_tokens=False)
    assert not hasattr(model, "point_token_norm")
    assert not any("token_norm" in name for name in model.state_dict())


def test_scan_tokens_carry_their_position_code():
    model, _ = new_model("tiny", seed=0)
    assert model.config.scan_position_code
    cloud = random_room(1)
    with torch.no_grad():
        scene = prepare_scene(cloud, None, cell_size=0.025, max_voxels=2000, seed=0)
        encoded = model.encode([scene])[0]
        positions = encoded.fused.positions
        # a token's position is the mean of its voxels' centres: inside its cell, within the room
        cell = 0.025 * 2 ** (len(model.point_backbone.config.stride))
        assert torch.all(positions >= encoded.fused.coords * cell - 1e-4)
        assert torch.all(positions <= (encoded.fused.coords + 1) * cell + 1e-4)
        base = model.project(encoded)
        encoded.fused.positions = positions + 0.5
        moved = model.project(encoded)
    assert not torch.allclose(base, moved)


def test_fusion_averages_positions_of_colocated_tokens():
    from graphwrit3r.model.network import CellTokens, fuse

    coords = torch.tensor([[0, 0, 0], [0, 0, 1]])
    a = CellTokens(coords, torch.zeros(2, 4), torch.tensor([[0.1, 0.1, 0.1], [0.1, 0.1, 0.9]]))
    b = CellTokens(coords[1:], torch.ones(1, 4), torch.tensor([[0.3, 0.1, 0.7]]))
    fused = fuse(a, b)
    assert torch.allclose(fused.positions, torch.tensor([[0.2, 0.1, 0.8]]))
