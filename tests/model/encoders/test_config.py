import json
import subprocess
import sys

import pytest
import torch

from graphwrit3r.model.encoders import (
    PRESETS,
    EncoderConfig,
    EncoderInputError,
    build_point_encoder,
    build_splat_encoder,
    encoder_config,
)

SPATIALLM_ENCODER_PARAMS = 108_461_184  # published Sonata encoder of SpatialLM 1.1, without input_proj
SPATIALLM_INPUT_PROJ_PARAMS = 294_912  # Linear(512 + 63 -> 512)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_round_trip_through_json(name):
    cfg = encoder_config(name)
    again = EncoderConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert again == cfg
    assert cfg.out_channels == cfg.enc_channels[-1]


def test_named_builders_set_input_channels():
    assert build_point_encoder("tiny").in_channels == 6
    assert build_splat_encoder("tiny").in_channels == 11
    assert build_point_encoder("default").out_channels == 128
    assert encoder_config("spatiallm-1.1").out_channels == 512


def test_unknown_preset_and_bad_configs_raise_typed_errors():
    with pytest.raises(EncoderInputError) as err:
        encoder_config("huge")
    assert err.value.code == "unknown_encoder_preset"
    for bad in ({"enc_channels": (8, 8, 16, 16, 30)}, {"stride": (2, 2)}, {"order": ("peano",)},
                {"max_scenes": 5000}, {"enc_patch_size": (0, 1, 1, 1, 1)}):
        with pytest.raises(EncoderInputError) as err:
            EncoderConfig(**bad)
        assert err.value.code == "bad_encoder_config"
    with pytest.raises(EncoderInputError):
        EncoderConfig.from_dict({"colour": 1})


def test_spatiallm_preset_parameter_count():
    with torch.device("meta"):
        enc = build_point_encoder("spatiallm-1.1")
    total = sum(p.numel() for p in enc.parameters())
    proj = sum(p.numel() for p in enc.input_proj.parameters())
    assert (total - proj, proj) == (SPATIALLM_ENCODER_PARAMS, SPATIALLM_INPUT_PROJ_PARAMS)


def test_spatiallm_preset_names_and_shapes_equal_manifest(parity_dir):
    manifest = json.loads((parity_dir / "spatiallm11_full_state_dict_manifest.json").read_text())
    entries = manifest["point_backbone_and_projector"]
    expected = {k.removeprefix("point_backbone."): v for k, v in entries.items() if k.startswith("point_backbone.")}
    with torch.device("meta"):
        state = build_point_encoder("spatiallm-1.1").state_dict()
    assert list(state) == list(expected)
    assert {k: list(v.shape) for k, v in state.items()} == {k: v[0] for k, v in expected.items()}
    counts = manifest["counts"]
    assert counts["point_backbone_without_input_proj"] == SPATIALLM_ENCODER_PARAMS
    assert counts["point_backbone_input_proj"] == SPATIALLM_INPUT_PROJ_PARAMS


def test_default_preset_runs_forward_and_backward(voxels):
    torch.manual_seed(0)
    enc = build_splat_encoder("default")
    out = enc(voxels, torch.randn(len(voxels), 11))
    assert out.tokens.shape == (len(torch.unique(voxels // 16, dim=0)), 128)
    out.tokens.mean().backward()
    assert enc.embedding.stem.linear.weight.grad is not None


def test_reading_encoder_and_checkpoint_configs_does_not_import_torch():
    """A checkpoint's config is read by commands that never run the encoder (train --help, inspect)."""
    code = (
        "import sys\n"
        "from graphwrit3r.model.encoders import EncoderConfig, encoder_config\n"
        "import graphwrit3r.model.checkpoint.config\n"
        "import graphwrit3r.model.training.config\n"
        "assert 'torch' not in sys.modules, 'torch imported'\n"
        "from graphwrit3r.model.encoders import build_point_encoder\n"
        "assert 'torch' in sys.modules and callable(build_point_encoder)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
