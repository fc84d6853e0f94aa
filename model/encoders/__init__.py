"""Sparse voxel encoders (Sonata / Point Transformer V3) in pure PyTorch, for points and splats.

``build_point_encoder(preset)`` / ``build_splat_encoder(preset)`` → :class:`SonataEncoder`;
``enc(grid_coord [N,3] long, feat [N,C], batch [N] long)`` → :class:`EncoderOutput` with tokens at
the cells ``grid // 16`` sorted by (batch, x, y, z). The ``"spatiallm-1.1"`` preset loads SpatialLM
checkpoints by name (``spatiallm_encoder_state``) and reproduces SpatialLM's own outputs to ~3e-6
(``tests/model/encoders/test_parity.py``). Deliberate differences from the reference, all no-ops
for SpatialLM's single-scene, min-0 inputs except the first:

* serialization orders are deterministic (no ``randperm``); ``order_perms`` replays recorded ones;
* pooling does not subtract the batch minimum, so stage cells are exactly ``grid // 2^s``;
* patches follow PTv3's flash (per-scene) rule, so a scene's result does not depend on its batch;
* Hilbert codes use each scene's own depth, for the same reason;
* the pooled mean coordinate (which feeds nothing) is not computed.
"""

from importlib import import_module
from typing import TYPE_CHECKING

from graphwrit3r.model.encoders.config import PRESETS, EncoderConfig, encoder_config
from graphwrit3r.model.encoders.errors import EncoderInputError

if TYPE_CHECKING:
    from graphwrit3r.model.encoders.features import point_features, splat_features
    from graphwrit3r.model.encoders.sonata import (
        EncoderOutput,
        FineCells,
        SonataEncoder,
        build_point_encoder,
        build_splat_encoder,
        spatiallm_encoder_state,
    )

# The configs are plain dataclasses; the modules below need torch, so they load on first use and
# reading a checkpoint's config (or 'train --help') does not import torch.
_TORCH_EXPORTS = {
    "EncoderOutput": "sonata",
    "FineCells": "sonata",
    "SonataEncoder": "sonata",
    "build_point_encoder": "sonata",
    "build_splat_encoder": "sonata",
    "spatiallm_encoder_state": "sonata",
    "point_features": "features",
    "splat_features": "features",
}


def __getattr__(name: str):
    module = _TORCH_EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{module}"), name)


__all__ = [
    "PRESETS",
    "EncoderConfig",
    "EncoderInputError",
    "EncoderOutput",
    "FineCells",
    "SonataEncoder",
    "build_point_encoder",
    "build_splat_encoder",
    "encoder_config",
    "point_features",
    "spatiallm_encoder_state",
    "splat_features",
]
