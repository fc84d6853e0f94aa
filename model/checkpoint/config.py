"""Typed configuration of a GraphWrit3R checkpoint, saved as its ``config.json``."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

from graphwrit3r.model.encoders.config import EncoderConfig
from graphwrit3r.schemas.decoder_language import BinRanges

DEFAULT_PROMPT = (
    "<|im_start|>user\nList every object of this 3D scan as an oriented box (bins of 2.5 cm) and the "
    "relationships between them, as compact JSON.<|point_start|>{points}<|point_end|><|im_end|>\n"
    "<|im_start|>assistant\n"
)


def check_known_keys(cls: type, data: dict, what: str = "config") -> None:
    """Refuse keys a dataclass does not have: a typo in a config file must not pass silently."""
    unknown = set(data) - {f.name for f in fields(cls)}
    if unknown:
        raise ValueError(f"unknown {what} keys: {sorted(unknown)}")


@dataclass
class LLMConfig:
    """The Qwen2 decoder's shape (a subset of ``transformers.Qwen2Config``)."""

    hidden_size: int = 256
    intermediate_size: int = 768
    num_hidden_layers: int = 4
    num_attention_heads: int = 4
    num_key_value_heads: int = 2
    max_position_embeddings: int = 8192
    rope_theta: float = 10000.0
    rms_norm_eps: float = 1e-6
    tie_word_embeddings: bool = True
    vocab_size: int = 0  # filled from the tokenizer

    def to_qwen2(self, **extra: Any):
        from transformers import Qwen2Config

        return Qwen2Config(
            hidden_size=self.hidden_size,
            intermediate_size=self.intermediate_size,
            num_hidden_layers=self.num_hidden_layers,
            num_attention_heads=self.num_attention_heads,
            num_key_value_heads=self.num_key_value_heads,
            max_position_embeddings=self.max_position_embeddings,
            rope_theta=self.rope_theta,
            rms_norm_eps=self.rms_norm_eps,
            tie_word_embeddings=self.tie_word_embeddings,
            vocab_size=self.vocab_size,
            **extra,
        )


ENCODER_SECTIONS = ("point_encoder", "splat_encoder")


@dataclass
class GraphWriterConfig:
    """Everything needed to rebuild the network and its input/output conventions."""

    name: str = "graphwrit3r-default"
    version: str = "0.1.0"
    point_encoder: EncoderConfig = field(default_factory=EncoderConfig)
    splat_encoder: EncoderConfig = field(default_factory=EncoderConfig)  # its builder sets the 11 input channels
    llm: LLMConfig = field(default_factory=LLMConfig)
    bins: BinRanges = field(default_factory=BinRanges)
    prompt: str = DEFAULT_PROMPT
    cell_size: float = 0.025
    bin_origin_margin: float = 0.25  # position bin 0 lies this far below the grid origin
    framing: str = "robust"  # how the grid origin is found (model/preprocess/scene.py FRAMINGS)
    max_input_voxels: int = 24000  # per modality; larger scans are subsampled reproducibly
    # LayerNorm on each encoder's tokens before fusion/projection. Without it the point tokens'
    # shared offset grew ~700x during CPU training until every scan token looked alike to the LLM.
    # SpatialLM checkpoints have no such layer, hence off by default; new models turn it on.
    normalize_tokens: bool = False
    # Add a learned projection of each scan token's position code (its mean xyz in bins, the code
    # the bin tokens start from) to its embedding. Not in SpatialLM; new models turn it on.
    scan_position_code: bool = False
    # One scan token per cell of the encoder's penultimate stage (40 cm for the default encoder)
    # instead of its last (80 cm): the parent token plus a projection of the cell's own features
    # (``fine_proj``, zero at first so a coarse checkpoint starts as it was). About 4x the tokens.
    fine_tokens: bool = False
    # A linear head on each fine cell's features that says which trained labels the cell holds,
    # trained with TrainConfig.cell_class_weight so the encoder learns thin wall items and small
    # objects from dense labels; not in the paper, unused at inference. Needs fine_tokens.
    cell_class_head: bool = False
    eos_token_id: int = 0
    pad_token_id: int = 0
    point_start_token_id: int = 1
    point_end_token_id: int = 2
    torch_dtype: str = "float32"
    trained_labels: list[str] = field(default_factory=list)
    trained_predicates: list[str] = field(default_factory=list)
    training: dict = field(default_factory=dict)  # provenance: command, steps, data, scores

    def to_dict(self) -> dict:
        """Plain JSON values, as ``config.json`` holds them (the encoders' tuples as lists)."""
        out = asdict(self)
        for key in ENCODER_SECTIONS:
            out[key] = getattr(self, key).to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict) -> GraphWriterConfig:
        """Typed sections from ``config.json``; an unknown key anywhere is refused with its section's name."""
        check_known_keys(cls, data)
        values = dict(data)
        for key in ENCODER_SECTIONS:
            if isinstance(values.get(key), dict):
                values[key] = EncoderConfig.from_dict(values[key], section=key)
        if isinstance(values.get("llm"), dict):
            values["llm"] = LLMConfig(**values["llm"])
        if isinstance(values.get("bins"), dict):
            values["bins"] = BinRanges(**values["bins"])
        return cls(**values)
