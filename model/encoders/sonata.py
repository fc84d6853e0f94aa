"""Sonata / PTv3-m2 sparse voxel encoder in pure PyTorch (SpatialLM 1.1's point backbone).

embedding → stage 0 blocks → [GridPooling → blocks] × (stages − 1) → Fourier code of the final
cells concatenated and projected back (``input_proj``). Deterministic: block i of a stage attends
along serialization row i mod len(order); the rows of each stage can be permuted explicitly
(``order_perms``) to reproduce a reference run's random ``randperm`` draws.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import torch
from torch import Tensor, nn

from graphwrit3r.model.encoders.blocks import Block, Embedding
from graphwrit3r.model.encoders.config import (
    POINT_IN_CHANNELS,
    SPLAT_IN_CHANNELS,
    EncoderConfig,
    encoder_config,
)
from graphwrit3r.model.encoders.errors import EncoderInputError
from graphwrit3r.model.encoders.fourier import fourier_code
from graphwrit3r.model.encoders.point import Point
from graphwrit3r.model.encoders.pooling import CELL_BITS, GridPooling

# serialization depth = bit_length(max + 1) must stay <= 16 (3·16 code bits + scene bits < 63)
MAX_GRID_COORD = (1 << CELL_BITS) - 2


@dataclass
class FineCells:
    """The penultimate stage's cells (one pooling finer than the tokens), sorted by (batch, x, y, z).

    Why: a model can give the LLM one token per fine cell, built from its parent token plus the
    cell's own features, without a second encoder (see ``GraphWriterConfig.fine_tokens``).
    """

    feat: Tensor  # [M, C] output of the penultimate stage
    grid_coord: Tensor  # [M, 3] int64: input grid // (total stride / last stride)
    batch: Tensor  # [M] int64
    parent: Tensor  # [M] int64: row of each cell's token in ``EncoderOutput.tokens``
    voxel_to_cell: Tensor  # [N] int64: fine cell of every input voxel
    coord: Tensor | None = None  # [M, 3] mean of the ``coord`` passed in


@dataclass
class EncoderOutput:
    """Tokens at the final-stage cells, sorted by (batch, x, y, z)."""

    tokens: Tensor  # [K, D]
    grid_coord: Tensor  # [K, 3] int64: input grid // total stride
    batch: Tensor  # [K] int64
    voxel_to_token: Tensor  # [N] int64: token row of every input voxel
    coord: Tensor | None = None  # [K, 3] pooled mean of the ``coord`` passed in (None if none was)
    pooling_inverse: list[Tensor] = field(default_factory=list)  # per pooling: parent row -> pooled row
    trace: dict[str, Tensor] | None = None  # intermediates by fixture name when requested
    fine: FineCells | None = None  # the penultimate stage's cells, when ``forward(fine=True)``


class EncoderStage(nn.Module):
    """Optional ``down`` (GridPooling) followed by ``block0 … block{d-1}``."""

    def __init__(self, cfg: EncoderConfig, s: int) -> None:
        super().__init__()
        c = cfg.enc_channels[s]
        self.depth = cfg.enc_depths[s]
        if s > 0:
            self.down = GridPooling(cfg.enc_channels[s - 1], c, cfg.stride[s - 1], cfg.layernorm_eps)
        for i in range(self.depth):
            block = Block(
                c, cfg.enc_num_head[s], cfg.enc_patch_size[s], cfg.mlp_ratio, i, cfg.qkv_bias, cfg.layernorm_eps
            )
            self.add_module(f"block{i}", block)

    def forward(self, point: Point) -> Point:
        s = point.stage
        for i in range(self.depth):
            name = f"s{s}_b{i}"
            point.feat = getattr(self, f"block{i}")(point, name)
        point.record(f"s{s}_out", point.feat)
        return point


class SonataEncoder(nn.Module):
    """Sparse voxel encoder. ``forward(grid_coord, feat, batch)`` → :class:`EncoderOutput`."""

    def __init__(self, config: EncoderConfig | str = "default") -> None:
        super().__init__()
        self.config = encoder_config(config)
        cfg = self.config
        self.embedding = Embedding(cfg.in_channels, cfg.enc_channels[0], cfg.layernorm_eps)
        self.enc = nn.ModuleDict({f"enc{s}": EncoderStage(cfg, s) for s in range(cfg.num_stages)})
        if cfg.enable_fourier_encode:
            self.input_proj = nn.Linear(cfg.out_channels + cfg.fourier_channels, cfg.out_channels)

    @property
    def out_channels(self) -> int:
        return self.config.out_channels

    @property
    def in_channels(self) -> int:
        return self.config.in_channels

    def forward(
        self,
        grid_coord: Tensor,
        feat: Tensor,
        batch: Tensor | None = None,
        order_perms: Sequence[Sequence[int]] | None = None,
        trace: bool = False,
        coord: Tensor | None = None,
        fine: bool = False,
    ) -> EncoderOutput:
        """Encode voxels; rows need not be sorted, and several scenes may share one call.

        ``order_perms``: per stage, a permutation of ``config.order`` rows (all stages, or all but
        stage 0, which then keeps the identity). Default: identity, or rolled by the stage index
        when ``config.rotate_orders_per_stage``. ``coord`` (metres [N, 3], optional) is only carried
        and averaged by the poolings, to give ``EncoderOutput.coord``. ``trace=True`` records the
        intermediates under the parity fixture's array names in ``EncoderOutput.trace``.
        ``fine=True`` also returns the penultimate stage's cells (:class:`FineCells`).
        """
        cfg = self.config
        if fine and cfg.num_stages < 2:
            raise EncoderInputError("no_fine_stage", "fine cells need an encoder with at least two stages")
        grid_coord, feat, batch, num_scenes = self._checked_inputs(grid_coord, feat, batch)
        perms = self._stage_perms(order_perms)
        if coord is not None and (not isinstance(coord, Tensor) or coord.shape != grid_coord.shape):
            raise EncoderInputError("bad_coord", f"coord must be a [{len(grid_coord)}, 3] tensor")
        point = Point(
            coord=None if coord is None else coord.to(device=grid_coord.device, dtype=torch.float32),
            feat=self.embedding(feat),
            grid_coord=grid_coord,
            batch=batch,
            num_scenes=num_scenes,
            trace={} if trace else None,
        )
        point.record("embed_feat", point.feat)
        penultimate: Point | None = None
        for s in range(cfg.num_stages):
            stage = self.enc[f"enc{s}"]
            if s > 0:
                if fine and s == cfg.num_stages - 1:
                    penultimate = point
                point = stage.down(point)
            used_rows = None if trace else min(len(cfg.order), cfg.enc_depths[s])
            point.serialize(cfg.order, perms[s], used_rows)
            point.record(f"s{s}_serialized_order", point.serialized_order)
            point.record(f"s{s}_serialized_code", point.serialized_code)
            point = stage(point)
        tokens, cells, token_batch, to_token, token_coord = self._final_tokens(point, grid_coord.shape[0])
        if cfg.enable_fourier_encode:
            code = fourier_code(cells, cfg.num_bins // cfg.total_stride, cfg.fourier_bands, cfg.fourier_sample_rate)
            point.record("fourier_code", code)
            tokens = self.input_proj(torch.cat([tokens, code.to(tokens.dtype)], dim=1))
        point.record("tokens", tokens)
        return EncoderOutput(
            tokens=tokens,
            grid_coord=cells,
            batch=token_batch,
            voxel_to_token=to_token,
            coord=token_coord,
            pooling_inverse=point.pooling_inverse,
            trace=point.trace,
            fine=None if penultimate is None else self._fine_cells(penultimate, to_token),
        )

    def _fine_cells(self, point: Point, voxel_to_token: Tensor) -> FineCells:
        """The penultimate stage's rows in (batch, x, y, z) order and the token each pools into."""
        feat, cells, batch, to_cell, coord = self._final_tokens(point, voxel_to_token.shape[0])
        parent = torch.empty(cells.shape[0], dtype=torch.long, device=cells.device)
        parent[to_cell] = voxel_to_token  # every voxel of a fine cell pools into the same token
        return FineCells(feat=feat, grid_coord=cells, batch=batch, parent=parent, voxel_to_cell=to_cell, coord=coord)

    def _final_tokens(self, point: Point, n_in: int) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor | None]:
        """Final rows in (batch, x, y, z) order, plus the input-voxel → token map."""
        to_token = torch.arange(n_in, device=point.grid_coord.device)
        for cluster in point.pooling_inverse:
            to_token = cluster[to_token]
        if point.pooling_inverse:  # pooled rows are already sorted (unique's output order)
            return point.feat, point.grid_coord, point.batch, to_token, point.coord
        g = point.grid_coord
        key = ((point.batch << CELL_BITS | g[:, 0]) << CELL_BITS | g[:, 1]) << CELL_BITS | g[:, 2]
        order = torch.argsort(key)
        rank = torch.empty_like(order)
        rank[order] = torch.arange(order.numel(), device=order.device)
        coord = None if point.coord is None else point.coord[order]
        return point.feat[order], g[order], point.batch[order], rank[to_token], coord

    def _stage_perms(self, order_perms: Sequence[Sequence[int]] | None) -> list[tuple[int, ...]]:
        cfg = self.config
        r, s = len(cfg.order), cfg.num_stages
        if order_perms is None:
            shift = [(i if cfg.rotate_orders_per_stage else 0) for i in range(s)]
            return [tuple((j + shift[i]) % r for j in range(r)) for i in range(s)]
        perms = [tuple(int(v) for v in p) for p in order_perms]
        if len(perms) == s - 1:
            perms = [tuple(range(r)), *perms]
        if len(perms) != s or any(sorted(p) != list(range(r)) for p in perms):
            raise EncoderInputError(
                "bad_order_perms",
                f"order_perms must hold {s} (or {s - 1}) permutations of range({r})",
                {"got": [list(p) for p in perms]},
            )
        return perms

    def _checked_inputs(
        self, grid_coord: Tensor, feat: Tensor, batch: Tensor | None
    ) -> tuple[Tensor, Tensor, Tensor, int]:
        cfg = self.config
        if not isinstance(grid_coord, Tensor) or not isinstance(feat, Tensor):
            raise EncoderInputError("bad_input_type", "grid_coord and feat must be torch tensors")
        if grid_coord.dim() != 2 or grid_coord.shape[1] != 3:
            raise EncoderInputError("bad_grid_shape", f"grid_coord must be [N, 3], got {list(grid_coord.shape)}")
        n = int(grid_coord.shape[0])
        if n == 0:
            raise EncoderInputError("empty_input", "the encoder needs at least one voxel")
        if n > cfg.max_voxels:
            raise EncoderInputError(
                "too_many_voxels", f"{n} voxels exceed the limit of {cfg.max_voxels}", {"limit": cfg.max_voxels}
            )
        if grid_coord.dtype.is_floating_point or grid_coord.dtype == torch.bool:
            raise EncoderInputError("bad_grid_dtype", f"grid_coord must be integer, got {grid_coord.dtype}")
        if feat.dim() != 2 or feat.shape[0] != n or feat.shape[1] != cfg.in_channels:
            raise EncoderInputError(
                "bad_feature_shape", f"feat must be [{n}, {cfg.in_channels}], got {list(feat.shape)}"
            )
        if not feat.dtype.is_floating_point:
            raise EncoderInputError("bad_feature_dtype", f"feat must be floating point, got {feat.dtype}")
        grid_coord = grid_coord.long()
        if bool((grid_coord < 0).any()) or bool((grid_coord > MAX_GRID_COORD).any()):
            raise EncoderInputError(
                "grid_out_of_range", f"grid coordinates must lie in [0, {MAX_GRID_COORD}]", {"max": MAX_GRID_COORD}
            )
        if not bool(torch.isfinite(feat).all()):
            raise EncoderInputError("non_finite_features", "feat contains NaN or infinite values")
        if batch is None:
            batch = torch.zeros(n, dtype=torch.long, device=grid_coord.device)
        if not isinstance(batch, Tensor) or batch.shape != (n,) or batch.dtype.is_floating_point:
            raise EncoderInputError("bad_batch", f"batch must be an integer tensor of shape [{n}]")
        batch = batch.long().to(grid_coord.device)
        if bool((batch < 0).any()):
            raise EncoderInputError("bad_batch", "batch indices must be >= 0")
        num_scenes = int(batch.max().item()) + 1
        if num_scenes > cfg.max_scenes:
            raise EncoderInputError(
                "too_many_scenes", f"{num_scenes} scenes exceed the limit of {cfg.max_scenes}",
                {"limit": cfg.max_scenes},
            )
        if feat.device != grid_coord.device:
            raise EncoderInputError("device_mismatch", "grid_coord and feat must be on the same device")
        feat = feat.to(self.embedding.stem.linear.weight.dtype)  # e.g. float64 input, bf16 weights
        return grid_coord, feat, batch, num_scenes


SPATIALLM_PREFIX = "point_backbone."


def spatiallm_encoder_state(checkpoint: Mapping[str, Tensor], prefix: str = SPATIALLM_PREFIX) -> dict[str, Tensor]:
    """The encoder's entries of a SpatialLM checkpoint, renamed for ``SonataEncoder.load_state_dict``."""
    return {k.removeprefix(prefix): v for k, v in checkpoint.items() if k.startswith(prefix)}


def build_point_encoder(config: EncoderConfig | str | dict = "default") -> SonataEncoder:
    """The point-cloud encoder (6 input channels, see ``point_features``)."""
    return SonataEncoder(encoder_config(config, in_channels=POINT_IN_CHANNELS))


def build_splat_encoder(config: EncoderConfig | str | dict = "default") -> SonataEncoder:
    """The Gaussian-splat encoder: same backbone, 11 input channels (see ``splat_features``)."""
    return SonataEncoder(encoder_config(config, in_channels=SPLAT_IN_CHANNELS))
