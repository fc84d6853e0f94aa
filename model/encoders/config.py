"""Typed encoder configuration and the named presets.

The config is saved in a model checkpoint's config.json (``to_dict``/``from_dict``), so every
field is a plain JSON value. Presets:

* ``"spatiallm-1.1"``: the Sonata (PTv3 m2) point encoder of SpatialLM 1.1; its ``state_dict`` names
  and shapes equal SpatialLM's ``point_backbone.*`` entries with that prefix removed.
* ``"default"``: the small encoder of the bundled default model, sized to train on 2 CPU cores.
* ``"tiny"``: for unit tests only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from graphwrit3r.model.encoders.errors import EncoderInputError

ORDER_NAMES = frozenset({"z", "z-trans", "hilbert", "hilbert-trans"})  # serialization orders the encoder knows

MAX_SCENES = 4096  # the scene index shares an int64 with 3×17 coordinate bits in the neighbour keys
POINT_IN_CHANNELS = 6  # xyz metres (relative to the grid origin) + rgb in [-1, 1]
SPLAT_IN_CHANNELS = 11  # rgb 3, opacity 1, quaternion 4, log-scale 3 (see features.py)


@dataclass(frozen=True)
class EncoderConfig:
    """Hyper-parameters of a :class:`SonataEncoder` (names follow Sonata's constructor)."""

    name: str = "custom"
    in_channels: int = POINT_IN_CHANNELS
    enc_depths: tuple[int, ...] = (1, 1, 1, 1, 1)
    enc_channels: tuple[int, ...] = (8, 8, 16, 16, 32)
    enc_num_head: tuple[int, ...] = (1, 1, 2, 2, 4)
    enc_patch_size: tuple[int, ...] = (16, 16, 16, 16, 16)
    stride: tuple[int, ...] = (2, 2, 2, 2)
    mlp_ratio: float = 2.0
    order: tuple[str, ...] = ("z", "z-trans")
    # False: block i of every stage uses order row i % len(order) (Sonata with shuffling off).
    # True: stage s starts at row s, so one-block stages still see every curve across the network.
    rotate_orders_per_stage: bool = False
    qkv_bias: bool = True
    layernorm_eps: float = 1e-5
    enable_fourier_encode: bool = True
    num_bins: int = 1280  # grid cells per axis at stage 0; fixes the Fourier normalisation
    fourier_bands: int = 10
    fourier_sample_rate: float = 60.0
    max_voxels: int = 4_000_000  # refuse larger inputs instead of running out of memory
    max_scenes: int = MAX_SCENES

    def __post_init__(self) -> None:
        for name in ("enc_depths", "enc_channels", "enc_num_head", "enc_patch_size", "stride", "order"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        self.validate()

    @property
    def num_stages(self) -> int:
        return len(self.enc_depths)

    @property
    def out_channels(self) -> int:
        return self.enc_channels[-1]

    @property
    def total_stride(self) -> int:
        return math.prod(self.stride)

    @property
    def fourier_channels(self) -> int:
        return 3 + 6 * self.fourier_bands if self.enable_fourier_encode else 0

    def validate(self) -> None:
        """Raise EncoderInputError(code="bad_encoder_config") on inconsistent settings."""
        s = len(self.enc_depths)
        problems = []
        if s < 1:
            problems.append("need at least one stage")
        for name in ("enc_channels", "enc_num_head", "enc_patch_size"):
            if len(getattr(self, name)) != s:
                problems.append(f"{name} must have {s} entries")
        if len(self.stride) != s - 1:
            problems.append(f"stride must have {s - 1} entries")
        if any(c % h for c, h in zip(self.enc_channels, self.enc_num_head, strict=False)):
            problems.append("each enc_channels entry must be divisible by its enc_num_head")
        if any(v < 1 for v in (*self.enc_depths, *self.enc_channels, *self.enc_num_head, *self.enc_patch_size)):
            problems.append("depths, channels, heads and patch sizes must be >= 1")
        if any(v < 2 for v in self.stride):
            problems.append("strides must be >= 2")
        if not self.order or any(o not in ORDER_NAMES for o in self.order):
            problems.append(f"order entries must be among {sorted(ORDER_NAMES)}")
        if self.in_channels < 1 or self.mlp_ratio <= 0 or self.max_voxels < 1 or self.max_scenes < 1:
            problems.append("in_channels, mlp_ratio, max_voxels and max_scenes must be positive")
        if self.max_scenes > MAX_SCENES:
            problems.append(f"max_scenes must be <= {MAX_SCENES}")
        if self.enable_fourier_encode and self.num_bins // self.total_stride < 2:
            problems.append("num_bins / total stride must be >= 2 for the Fourier code")
        if problems:
            raise EncoderInputError("bad_encoder_config", "; ".join(problems), {"config": self.name})

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], section: str = "encoder config") -> EncoderConfig:
        """The config a checkpoint's JSON holds; ``section`` names it in the error for a key no field has."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise EncoderInputError(
                "bad_encoder_config", f"unknown {section} keys {sorted(unknown)}; known: {sorted(known)}", {"section": section}
            )
        return cls(**data)

    def with_in_channels(self, in_channels: int) -> EncoderConfig:
        return replace(self, in_channels=in_channels)


PRESETS: dict[str, EncoderConfig] = {
    "spatiallm-1.1": EncoderConfig(
        name="spatiallm-1.1",
        enc_depths=(3, 3, 3, 12, 3),
        enc_channels=(48, 96, 192, 384, 512),
        enc_num_head=(3, 6, 12, 24, 32),
        enc_patch_size=(1024,) * 5,
        mlp_ratio=4.0,
        order=("z", "z-trans"),
    ),
    "default": EncoderConfig(
        name="default",
        enc_depths=(1, 1, 1, 1, 1),
        enc_channels=(24, 32, 64, 96, 128),
        enc_num_head=(1, 2, 4, 4, 8),
        enc_patch_size=(128,) * 5,
        mlp_ratio=2.0,
        order=("z", "z-trans", "hilbert", "hilbert-trans"),
        rotate_orders_per_stage=True,
    ),
    "tiny": EncoderConfig(
        name="tiny",
        enc_depths=(1, 1, 1, 1, 1),
        enc_channels=(8, 8, 16, 16, 32),
        enc_num_head=(1, 1, 2, 2, 4),
        enc_patch_size=(16,) * 5,
        mlp_ratio=2.0,
        order=("z", "z-trans", "hilbert", "hilbert-trans"),
        rotate_orders_per_stage=True,
    ),
}


def encoder_config(name_or_config: str | EncoderConfig | dict, in_channels: int | None = None) -> EncoderConfig:
    """A preset by name (``"default"``, ``"spatiallm-1.1"``, ``"tiny"``), a dict, or a config as is."""
    if isinstance(name_or_config, EncoderConfig):
        cfg = name_or_config
    elif isinstance(name_or_config, dict):
        cfg = EncoderConfig.from_dict(name_or_config)
    elif name_or_config in PRESETS:
        cfg = PRESETS[name_or_config]
    else:
        raise EncoderInputError(
            "unknown_encoder_preset", f"no encoder preset {name_or_config!r}; known: {sorted(PRESETS)}"
        )
    return cfg if in_channels is None else cfg.with_in_channels(in_channels)
