"""Checkpoint directories: save, load (ours and SpatialLM 1.1's), always offline.

Layout: ``config.json`` (``GraphWriterConfig`` + ``model_type``), ``model.safetensors``,
``tokenizer.json`` + ``tokenizer_config.json``, ``generation_config.json``.
"""

from __future__ import annotations

import json
from dataclasses import replace
from importlib import resources
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from graphwrit3r.model.checkpoint.config import GraphWriterConfig, LLMConfig
from graphwrit3r.model.language.tokenizer import POINT_END, POINT_START, load_tokenizer
from graphwrit3r.model.network import GraphWriterModel

MODEL_TYPE = "graphwrit3r"
SPATIALLM_MODEL_TYPE = "spatiallm_qwen"
WEIGHTS_FILE = "model.safetensors"


def default_model_dir() -> Path:
    """The checkpoint bundled inside the installed package."""
    return Path(str(resources.files("graphwrit3r.model").joinpath("weights", "default")))


def _state_dict_for_saving(model: GraphWriterModel) -> dict[str, torch.Tensor]:
    state = {k: v.detach().contiguous() for k, v in model.state_dict().items()}
    if model.config.llm.tie_word_embeddings:
        state.pop("llm.lm_head.weight", None)  # shares storage with the embedding
    return state


def save_checkpoint(model: GraphWriterModel, tokenizer, directory: str | Path, dtype: torch.dtype | None = None) -> Path:
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    state = _state_dict_for_saving(model)
    if dtype is not None:
        state = {k: v.to(dtype) if v.is_floating_point() else v for k, v in state.items()}
    save_file(state, str(directory / WEIGHTS_FILE), metadata={"format": "pt"})
    config = model.config.to_dict() | {"model_type": MODEL_TYPE}
    (directory / "config.json").write_text(json.dumps(config, indent=1))
    tokenizer.save_pretrained(str(directory))
    generation = {"eos_token_id": model.config.eos_token_id, "pad_token_id": model.config.pad_token_id, "do_sample": False}
    (directory / "generation_config.json").write_text(json.dumps(generation, indent=1))
    return directory


def _read_config(directory: Path) -> dict:
    path = directory / "config.json"
    if not path.is_file():
        raise FileNotFoundError(f"no config.json in {directory}")
    return json.loads(path.read_text())


def resolve_dtype(name: str | None, device: torch.device) -> torch.dtype:
    if name in (None, "auto"):
        return torch.bfloat16 if device.type == "cuda" and torch.cuda.is_bf16_supported() else torch.float32
    dtypes = {"float32": torch.float32, "fp32": torch.float32, "bfloat16": torch.bfloat16, "bf16": torch.bfloat16,
              "float16": torch.float16, "fp16": torch.float16}
    if name not in dtypes:
        raise ValueError(f"unknown dtype {name!r}; use one of {sorted(dtypes)}")
    return dtypes[name]


def resolve_device(name: str | None) -> torch.device:
    if name in (None, "auto"):
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def load_checkpoint(
    directory: str | Path, device: str | None = None, dtype: str | None = None, config_changes: dict | None = None
):
    """Return ``(model, tokenizer)`` from a local directory (ours or SpatialLM 1.1's).

    ``config_changes`` (e.g. ``{"fine_tokens": True}``) edits the saved config before the model is
    built; the parameters that only the changed model has keep their fresh initialisation.
    """
    directory = Path(directory)
    raw = _read_config(directory)
    model_type = raw.pop("model_type", MODEL_TYPE)
    tokenizer = load_tokenizer(directory)
    if model_type == SPATIALLM_MODEL_TYPE:
        config = spatiallm_config(raw, tokenizer)
        state = map_spatiallm_state_dict(_load_weights(directory))
    elif model_type == MODEL_TYPE:
        config = GraphWriterConfig.from_dict(raw)
        state = _load_weights(directory)
    else:
        raise ValueError(f"unsupported model_type {model_type!r} in {directory}")
    new_parameters: set[str] = set()
    if config_changes:
        with torch.device("meta"):
            before = set(GraphWriterModel(config).state_dict())
        config = GraphWriterConfig.from_dict(config.to_dict() | config_changes)
    model = GraphWriterModel(config)
    if config_changes:
        new_parameters = set(model.state_dict()) - before
    missing, unexpected = model.load_state_dict(state, strict=False)
    missing = [k for k in missing if k not in new_parameters]
    missing = [k for k in missing if not (k == "llm.lm_head.weight" and config.llm.tie_word_embeddings)]
    if model_type == SPATIALLM_MODEL_TYPE:
        missing = [k for k in missing if not k.startswith("splat_backbone.")]
        init_splat_from_point(model)
    if missing or unexpected:
        raise ValueError(f"checkpoint does not fit the model: missing {missing[:8]}, unexpected {unexpected[:8]}")
    if config.llm.tie_word_embeddings:
        model.llm.tie_weights()
    torch_device = resolve_device(device)
    model.to(device=torch_device, dtype=resolve_dtype(dtype, torch_device)).eval()
    return model, tokenizer


def _load_weights(directory: Path) -> dict[str, torch.Tensor]:
    files = sorted(directory.glob("*.safetensors"))
    if not files:
        raise FileNotFoundError(f"no *.safetensors weights in {directory}")
    state: dict[str, torch.Tensor] = {}
    for file in files:
        state.update(load_file(str(file)))
    return state


# --- SpatialLM 1.1 --------------------------------------------------------------------------


def map_spatiallm_state_dict(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """SpatialLM names -> ours: encoder and projector keep their names, the LLM moves under ``llm.``."""
    mapped = {}
    for name, tensor in state.items():
        if name.startswith(("point_backbone.", "point_proj.")):
            mapped[name] = tensor
        elif name.startswith(("model.", "lm_head.")):
            mapped["llm." + name] = tensor
        else:
            raise ValueError(f"unexpected SpatialLM weight {name!r}")
    return mapped


def spatiallm_config(raw: dict, tokenizer) -> GraphWriterConfig:
    """A GraphWriterConfig for a SpatialLM 1.1 checkpoint directory's config.json."""
    from graphwrit3r.model.encoders import EncoderConfig, encoder_config
    from graphwrit3r.model.encoders.config import SPLAT_IN_CHANNELS

    point = encoder_config("spatiallm-1.1")
    if "point_config" in raw:  # SpatialLM's Sonata kwargs; keep the ones that shape the network
        known = set(EncoderConfig.__dataclass_fields__)
        point = EncoderConfig.from_dict(point.to_dict() | {k: v for k, v in raw["point_config"].items() if k in known})
    splat = replace(point, in_channels=SPLAT_IN_CHANNELS, name=f"{point.name}-splat")
    llm = LLMConfig(
        hidden_size=raw["hidden_size"],
        intermediate_size=raw["intermediate_size"],
        num_hidden_layers=raw["num_hidden_layers"],
        num_attention_heads=raw["num_attention_heads"],
        num_key_value_heads=raw.get("num_key_value_heads", raw["num_attention_heads"]),
        max_position_embeddings=raw.get("max_position_embeddings", 32768),
        rope_theta=raw.get("rope_theta", 1000000.0),
        rms_norm_eps=raw.get("rms_norm_eps", 1e-6),
        tie_word_embeddings=raw.get("tie_word_embeddings", True),
        vocab_size=raw["vocab_size"],
    )
    vocab = tokenizer.get_vocab()
    return GraphWriterConfig(
        name="spatiallm-1.1",
        version=str(raw.get("transformers_version", "1.1")),
        point_encoder=point,
        splat_encoder=splat,
        llm=llm,
        eos_token_id=tokenizer.eos_token_id if tokenizer.eos_token_id is not None else 0,
        pad_token_id=tokenizer.pad_token_id if tokenizer.pad_token_id is not None else 0,
        point_start_token_id=vocab.get(POINT_START, raw.get("point_start_token_id", 0)),
        point_end_token_id=vocab.get(POINT_END, raw.get("point_end_token_id", 0)),
        max_input_voxels=0,
    )


def init_splat_from_point(model: GraphWriterModel) -> None:
    """Chorus-style start: the splat encoder copies every point-encoder weight whose shape fits."""
    point = model.point_backbone.state_dict()
    splat = model.splat_backbone.state_dict()
    copied = {k: point[k] for k, v in splat.items() if k in point and point[k].shape == v.shape}
    model.splat_backbone.load_state_dict(copied, strict=False)
