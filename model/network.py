"""The GraphWrit3R network: two sparse encoders, fusion, projector, Qwen2 decoder — one model, one file.

Parameter names follow SpatialLM (``point_backbone.*``, ``point_proj.0/2``, and the LLM's
``model.*`` / ``lm_head.*`` under ``llm.``) so published checkpoints map by name.

Position code: one smooth code of bin values, shared by the bin-token embeddings and the scan tokens' positions.

``code(b)`` = [sin(2πb/p_k), cos(2πb/p_k)] with periods p_k from 2·num_bins down to 3 bins, so
nearby bins get similar codes. New models start their bin-token embeddings as this code and add
a learned projection of each scan token's (x, y, z) code to its embedding: a decoder can then find
the bins to write by comparing with what it reads, instead of learning 1,280 bins from nothing.

Fusion: both encoders emit tokens at the same cells of the shared grid, in lexicographic (x, y, z)
order. Where both modalities are present, a cell's token is the mean of the two; a cell that only one modality
has is dropped (it is more likely a floater or a hole than a real surface). One modality alone
passes through unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import torch
from torch import nn
from transformers import Qwen2ForCausalLM

from graphwrit3r.model.checkpoint.config import GraphWriterConfig
from graphwrit3r.model.encoders import build_point_encoder, build_splat_encoder
from graphwrit3r.model.io.voxelize import cell_keys
from graphwrit3r.model.preprocess.scene import EncoderInput, PreparedScene

# --- position code ---------------------------------------------------------------


def sinusoidal_code(bins: torch.Tensor, num_bins: int, dim: int) -> torch.Tensor:
    """[..., dim] float32 code of (fractional) bin values ``bins`` [...]; zero-padded when dim is odd."""
    half = dim // 2
    periods = torch.logspace(math.log10(2 * num_bins), math.log10(3.0), half, dtype=torch.float64, device=bins.device)
    angles = bins.to(torch.float64)[..., None] * (2 * math.pi / periods)
    code = torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)
    if code.shape[-1] < dim:
        code = torch.cat([code, code.new_zeros(*code.shape[:-1], dim - code.shape[-1])], dim=-1)
    return code.to(torch.float32)


def sinusoidal_bin_codes(num_bins: int, dim: int, std: float) -> torch.Tensor:
    """[num_bins, dim] codes of the integer bins, scaled to element std ``std`` (an embedding's init)."""
    codes = sinusoidal_code(torch.arange(num_bins), num_bins, dim).double()
    return (codes * (std / codes.std())).to(torch.float32)


# --- fusion ------------------------------------------------------------------------


TOKEN_KEY_RANGE = 1 << 21  # cell coordinates below 2^21 per axis: room for any grid the voxelizer allows


@dataclass
class CellTokens:
    """Tokens of one scene: ``coords`` [K, 3] (long) and ``tokens`` [K, D], coords sorted lexicographically."""

    coords: torch.Tensor
    tokens: torch.Tensor
    positions: torch.Tensor | None = None  # [K, 3] metres from the grid origin: mean of the token's voxels
    detail: torch.Tensor | None = None  # [K, C] a fine cell's own features (fine tokens; ``tokens`` is its parent's)
    voxel_cell: torch.Tensor | None = None  # [N] row of each input voxel's fine cell (fine tokens, one modality)


def colocated(point: CellTokens, splat: CellTokens) -> tuple[torch.Tensor, torch.Tensor]:
    """Index pairs (into point, into splat) of cells both modalities occupy, in cell order."""
    pk, sk = cell_keys(point.coords, TOKEN_KEY_RANGE), cell_keys(splat.coords, TOKEN_KEY_RANGE)
    if pk.numel() == 0 or sk.numel() == 0:
        empty = torch.zeros(0, dtype=torch.long, device=pk.device)
        return empty, empty
    pos = torch.searchsorted(sk, pk).clamp(max=sk.numel() - 1)
    hit = sk[pos] == pk
    return torch.nonzero(hit).flatten(), pos[hit]


def fuse(point: CellTokens | None, splat: CellTokens | None) -> CellTokens:
    """Average co-located tokens, drop one-modality cells; a lone modality passes through."""
    if point is None and splat is None:
        raise ValueError("fuse needs at least one modality")
    if splat is None:
        return point
    if point is None:
        return splat
    pi, si = colocated(point, splat)
    positions = None
    if point.positions is not None and splat.positions is not None:
        positions = (point.positions[pi] + splat.positions[si]) / 2
    detail = None
    if point.detail is not None and splat.detail is not None:
        detail = (point.detail[pi] + splat.detail[si]) / 2
    tokens = (point.tokens[pi] + splat.tokens[si]) / 2
    return CellTokens(coords=point.coords[pi], tokens=tokens, positions=positions, detail=detail)


# --- the network ---------------------------------------------------------------------


@dataclass
class EncodedScene:
    """Encoder output of one scene before projection (needed separately by the alignment loss)."""

    point: CellTokens | None
    splat: CellTokens | None
    fused: CellTokens


def _run_encoder(
    encoder: nn.Module, inputs: Sequence[EncoderInput | None], device: torch.device, cell_size: float, fine: bool = False
) -> list[CellTokens | None]:
    """Encode every present input of one modality in one batched call; positions = pooled voxel centres.

    ``fine``: cells of the penultimate stage, each with its parent's token and its own ``detail``.
    """
    present = [i for i, x in enumerate(inputs) if x is not None]
    results: list[CellTokens | None] = [None] * len(inputs)
    if not present:
        return results
    coords = torch.cat([torch.as_tensor(inputs[i].grid_coord, dtype=torch.long) for i in present]).to(device)
    feats = torch.cat([torch.as_tensor(inputs[i].feat, dtype=torch.float32) for i in present]).to(device)
    batch = torch.cat(
        [torch.full((len(inputs[i].grid_coord),), b, dtype=torch.long) for b, i in enumerate(present)]
    ).to(device)
    centres = (coords.to(torch.float32) + 0.5) * cell_size
    out = encoder(grid_coord=coords, feat=feats, batch=batch, coord=centres, fine=fine)
    voxel_start = 0
    for b, i in enumerate(present):
        voxel_end = voxel_start + len(inputs[i].grid_coord)
        if out.fine is not None:
            cells = out.fine
            rows = cells.batch == b
            first_cell = int((cells.batch < b).sum())  # cells are sorted by batch
            results[i] = CellTokens(
                coords=cells.grid_coord[rows],
                tokens=out.tokens[cells.parent[rows]],
                positions=cells.coord[rows],
                detail=cells.feat[rows],
                voxel_cell=cells.voxel_to_cell[voxel_start:voxel_end] - first_cell,
            )
        else:
            rows = out.batch == b
            results[i] = CellTokens(coords=out.grid_coord[rows], tokens=out.tokens[rows], positions=out.coord[rows])
        voxel_start = voxel_end
    return results


def _normalized(cells: CellTokens | None, norm: nn.Module, detail_norm: nn.Module | None) -> CellTokens | None:
    if cells is None:
        return None
    detail = cells.detail if cells.detail is None or detail_norm is None else detail_norm(cells.detail)
    return replace(cells, tokens=norm(cells.tokens), detail=detail)


class GraphWriterModel(nn.Module):
    def __init__(self, config: GraphWriterConfig) -> None:
        super().__init__()
        self.config = config
        self.point_backbone = build_point_encoder(config.point_encoder)
        self.splat_backbone = build_splat_encoder(config.splat_encoder)
        width = self.point_backbone.out_channels
        hidden = config.llm.hidden_size
        self.point_proj = nn.Sequential(nn.Linear(width, width), nn.GELU(), nn.Linear(width, hidden))
        if config.normalize_tokens:
            self.point_token_norm = nn.LayerNorm(width)
            self.splat_token_norm = nn.LayerNorm(width)
        if config.scan_position_code:
            self.position_proj = nn.Linear(3 * hidden, hidden)
        if config.fine_tokens:
            detail = self.point_backbone.config.enc_channels[-2]
            if self.splat_backbone.config.enc_channels[-2] != detail:
                raise ValueError("fine tokens need the same penultimate width in both encoders")
            if config.normalize_tokens:
                self.point_detail_norm = nn.LayerNorm(detail)
                self.splat_detail_norm = nn.LayerNorm(detail)
            self.fine_proj = nn.Linear(detail, hidden)
            nn.init.zeros_(self.fine_proj.weight)  # a coarse checkpoint's behaviour is the starting point
            nn.init.zeros_(self.fine_proj.bias)
        if config.cell_class_head:
            if not (config.fine_tokens and config.trained_labels):
                raise ValueError("a cell class head needs fine tokens and trained labels")
            labels = len(config.trained_labels)
            self.cell_class_head = nn.Linear(detail, labels)
            nn.init.zeros_(self.cell_class_head.weight)  # no gradient reaches the encoder until the head has learnt
            # each label starts at probability 1/labels: at 1/2 the loss starts at 160 * 0.69 and AdamW,
            # whose steps are lr-sized, would take thousands of steps just to learn that most cells are empty
            nn.init.constant_(self.cell_class_head.bias, -math.log(labels - 1))
        self.llm = Qwen2ForCausalLM(config.llm.to_qwen2(pad_token_id=config.pad_token_id, eos_token_id=config.eos_token_id))

    @property
    def device(self) -> torch.device:
        return self.point_proj[0].weight.device

    def encode(self, scenes: Sequence[PreparedScene]) -> list[EncodedScene]:
        device = self.device
        cell = self.config.cell_size
        fine = self.config.fine_tokens
        points = _run_encoder(self.point_backbone, [s.point for s in scenes], device, cell, fine)
        splats = _run_encoder(self.splat_backbone, [s.splat for s in scenes], device, cell, fine)
        if self.config.normalize_tokens:
            point_detail = getattr(self, "point_detail_norm", None)
            splat_detail = getattr(self, "splat_detail_norm", None)
            points = [_normalized(t, self.point_token_norm, point_detail) for t in points]
            splats = [_normalized(t, self.splat_token_norm, splat_detail) for t in splats]
        return [EncodedScene(point=p, splat=s, fused=fuse(p, s)) for p, s in zip(points, splats, strict=True)]

    def project(self, encoded: EncodedScene) -> torch.Tensor:
        """[K, hidden] LLM-space embeddings of one scene's fused tokens."""
        tokens = encoded.fused.tokens
        dtype = self.point_proj[0].weight.dtype
        embeds = self.point_proj(tokens.to(dtype))
        if self.config.fine_tokens:
            embeds = embeds + self.fine_proj(encoded.fused.detail.to(dtype))
        if self.config.scan_position_code:
            embeds = embeds + self.position_proj(self.position_code(encoded.fused.positions).to(dtype))
        return embeds

    def cell_class_logits(self, cells: CellTokens) -> torch.Tensor:
        """[M, labels] logits of which trained labels each fine cell of one modality holds (training aid)."""
        return self.cell_class_head(cells.detail.to(self.cell_class_head.weight.dtype))

    def position_code(self, positions: torch.Tensor) -> torch.Tensor:
        """[K, 3·hidden] code of token positions (metres from the grid origin) in fractional position bins."""
        bins = self.config.bins
        # bin 0 lies bin_origin_margin below the grid origin (see inputs.prepare_scene)
        value = positions.to(torch.float32) + self.config.bin_origin_margin - bins.world_min
        fractional = value / (bins.world_max - bins.world_min) * bins.num_bins
        code = sinusoidal_code(fractional, bins.num_bins, self.config.llm.hidden_size)
        return code.reshape(len(positions), -1)

    def embed_ids(self, ids: torch.Tensor) -> torch.Tensor:
        return self.llm.get_input_embeddings()(ids)


def token_alignment_pairs(encoded: EncodedScene) -> tuple[torch.Tensor, torch.Tensor] | None:
    """Co-located (point, splat) token pairs of a dual-modality scene, or None.

    With fine tokens the pairs are the parent tokens of the co-located fine cells (the encoders'
    outputs, which is what the alignment loss aligns).
    """
    if encoded.point is None or encoded.splat is None:
        return None
    pi, si = colocated(encoded.point, encoded.splat)
    if pi.numel() == 0:
        return None
    return encoded.point.tokens[pi], encoded.splat.tokens[si]
