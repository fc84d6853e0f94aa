"""Checkpoint loading: our own directories and SpatialLM 1.1's weight layout."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from safetensors.torch import save_file

from graphwrit3r.model.checkpoint.factory import new_model, new_tokenizer
from graphwrit3r.model.checkpoint.store import load_checkpoint, map_spatiallm_state_dict, spatiallm_config
from graphwrit3r.model.network import GraphWriterModel

MANIFEST = Path(__file__).resolve().parents[4] / "shared" / "parity" / "spatiallm11_full_state_dict_manifest.json"


def _spatiallm_raw_config(llm: dict, point_config: dict | None = None) -> dict:
    raw = {"model_type": "spatiallm_qwen", **llm}
    if point_config is not None:
        raw["point_config"] = point_config
    return raw


def test_full_spatiallm_manifest_maps_onto_our_model_with_nothing_missing_or_unexpected():
    if not MANIFEST.exists():
        pytest.skip("shared/parity manifest not available")
    manifest = json.loads(MANIFEST.read_text())
    names = {k: v[0] for k, v in manifest["point_backbone_and_projector"].items() if v[2] == "param" or True}
    names |= manifest["llm"]
    llm = manifest["llm_config"]
    tokenizer = new_tokenizer()
    config = spatiallm_config(_spatiallm_raw_config(llm, manifest["point_config"]), tokenizer)
    with torch.device("meta"):
        model = GraphWriterModel(config)
    ours = {k: list(v.shape) for k, v in model.state_dict().items() if not k.startswith("splat_backbone.")}
    mapped = {k: list(v) for k, v in map_spatiallm_state_dict({n: torch.empty(0) for n in names}).items()}
    mapped = {k: list(names[k[4:]] if k.startswith("llm.") else names[k]) for k in mapped}
    if config.llm.tie_word_embeddings:
        ours.pop("llm.lm_head.weight", None)
        mapped.pop("llm.lm_head.weight", None)
    assert set(mapped) == set(ours)
    assert all(mapped[k] == ours[k] for k in ours)


def test_spatiallm_directory_loads_with_zero_missing_keys(tmp_path):
    """A small SpatialLM-layout directory (their names, their config keys) loads end to end."""
    ours, tokenizer = new_model("tiny")
    point_config = {"in_channels": 6, "order": ["z", "z-trans"], "stride": [2, 2, 2, 2], "enc_depths": [1, 1, 1, 1, 1],
                    "enc_channels": [8, 8, 16, 16, 32], "enc_num_head": [1, 1, 2, 2, 4], "enc_patch_size": [16] * 5,
                    "mlp_ratio": 2, "mask_token": True, "enc_mode": True, "num_bins": 1280}
    llm = {"hidden_size": 64, "intermediate_size": 128, "num_hidden_layers": 2, "num_attention_heads": 4,
           "num_key_value_heads": 2, "vocab_size": len(tokenizer), "tie_word_embeddings": True}
    config = spatiallm_config(_spatiallm_raw_config(llm, point_config), tokenizer)
    donor = GraphWriterModel(config)
    theirs = {}
    for name, tensor in donor.state_dict().items():
        if name.startswith("splat_backbone.") or name == "llm.lm_head.weight":
            continue
        theirs[name[4:] if name.startswith("llm.") else name] = tensor.clone()
    save_file(theirs, str(tmp_path / "model.safetensors"))
    (tmp_path / "config.json").write_text(json.dumps(_spatiallm_raw_config(llm, point_config)))
    tokenizer.save_pretrained(str(tmp_path))
    model, _ = load_checkpoint(tmp_path, device="cpu")
    loaded = model.state_dict()
    for name, tensor in theirs.items():
        key = name if name.startswith(("point_backbone.", "point_proj.")) else "llm." + name
        assert torch.equal(loaded[key], tensor)
    # the splat encoder starts from the point encoder wherever shapes agree (Chorus-style init)
    shared = [k for k in loaded if k.startswith("splat_backbone.") and "stem" not in k and "embedding" not in k]
    assert shared and all(
        torch.equal(loaded[k], loaded["point_backbone." + k[len("splat_backbone."):]]) for k in shared
    )
    del ours


def test_unknown_model_type_is_refused(tmp_path):
    _, tokenizer = new_model("tiny")
    tokenizer.save_pretrained(str(tmp_path))
    (tmp_path / "config.json").write_text(json.dumps({"model_type": "llama"}))
    with pytest.raises(ValueError, match="unsupported model_type"):
        load_checkpoint(tmp_path)


def test_config_changes_give_fine_tokens_that_start_from_the_coarse_projection(tiny_checkpoint, tmp_path):
    from graphwrit3r.model.checkpoint.store import save_checkpoint
    from graphwrit3r.model.graph_writer import GraphWriter
    from graphwrit3r.model.preprocess.scene import prepare_scene

    from ..conftest import random_room, splats_from

    coarse, _ = load_checkpoint(tiny_checkpoint, device="cpu")
    fine, tokenizer = load_checkpoint(tiny_checkpoint, device="cpu", config_changes={"fine_tokens": True})
    assert fine.config.fine_tokens and not coarse.config.fine_tokens
    cloud = random_room(3)
    c = coarse.config
    for splats in (None, splats_from(cloud)):
        scene = prepare_scene(cloud, splats, cell_size=c.cell_size, max_voxels=c.max_input_voxels)
        with torch.no_grad():
            ec, ef = coarse.encode([scene])[0], fine.encode([scene])[0]
            assert len(ef.fused.tokens) > len(ec.fused.tokens)
            coarse_row = {tuple(x): i for i, x in enumerate(ec.fused.coords.tolist())}
            parents = torch.tensor([coarse_row[tuple(x)] for x in (ef.fused.coords // 2).tolist()])
            if splats is None:  # point-only: every fine cell carries its parent's projected token
                torch.testing.assert_close(fine.point_proj(ef.fused.tokens), coarse.point_proj(ec.fused.tokens)[parents])
            position = fine.position_proj(fine.position_code(ef.fused.positions)) if c.scan_position_code else 0
            torch.testing.assert_close(fine.project(ef), fine.point_proj(ef.fused.tokens) + position)  # fine_proj is 0
    save_checkpoint(fine, tokenizer, tmp_path / "fine")
    graph = GraphWriter.from_pretrained(tmp_path / "fine", device="cpu").generate(point_cloud=cloud)
    ids = {o.id for o in graph.objects}  # the fine model decodes end to end into a valid graph
    assert all(r.subject in ids and r.object in ids for r in graph.relationships)
    assert type(graph).model_validate_json(graph.model_dump_json()) == graph


def test_config_changes_do_not_excuse_weights_missing_for_other_reasons(tiny_checkpoint, tmp_path):
    from safetensors.torch import load_file

    for name in ("config.json", "tokenizer.json", "tokenizer_config.json"):
        if (Path(tiny_checkpoint) / name).exists():
            (tmp_path / name).write_bytes((Path(tiny_checkpoint) / name).read_bytes())
    state = load_file(str(Path(tiny_checkpoint) / "model.safetensors"))
    state.pop("point_proj.0.weight")
    save_file(state, str(tmp_path / "model.safetensors"))
    with pytest.raises(ValueError, match="point_proj.0.weight"):
        load_checkpoint(tmp_path, device="cpu", config_changes={"fine_tokens": True})


def test_encoder_sections_load_typed_and_save_as_they_were_read(tiny_checkpoint, tmp_path):
    from graphwrit3r.model.checkpoint.config import GraphWriterConfig
    from graphwrit3r.model.encoders import EncoderConfig

    raw = json.loads((tiny_checkpoint / "config.json").read_text())
    raw.pop("model_type")
    config = GraphWriterConfig.from_dict(raw)
    assert isinstance(config.point_encoder, EncoderConfig) and isinstance(config.splat_encoder, EncoderConfig)
    assert config.splat_encoder.in_channels == 11 and config.point_encoder.enc_channels == tuple(raw["point_encoder"]["enc_channels"])
    assert json.loads(json.dumps(config.to_dict())) == raw  # the file a save writes is the file that was read


def test_an_unknown_encoder_key_is_refused_with_its_section(tiny_checkpoint, tmp_path):
    from graphwrit3r.model.encoders import EncoderInputError

    for name in ("config.json", "model.safetensors", "tokenizer.json", "tokenizer_config.json"):
        (tmp_path / name).write_bytes((tiny_checkpoint / name).read_bytes())
    raw = json.loads((tmp_path / "config.json").read_text())
    raw["splat_encoder"]["enc_depth"] = [1]  # a typo of enc_depths
    (tmp_path / "config.json").write_text(json.dumps(raw))
    with pytest.raises(EncoderInputError, match=r"unknown splat_encoder keys \['enc_depth'\]") as caught:
        load_checkpoint(tmp_path)
    assert caught.value.code == "bad_encoder_config"
