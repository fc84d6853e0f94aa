"""The GraphWrit3R network: two sparse encoders, fusion, projector, Qwen2 decoder.

Parameter names follow SpatialLM (``point_backbone.*``, ``point_proj.0/2``, and the LLM's
``model.*`` / ``lm_head.*`` under ``llm.``) so published checkpoints map by name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import torch
from torch import nn
from transformers import Qwen2ForCausalLM

from graphwrit3r.model.config import GraphWriterConfig
from graphwrit3r.model.encoders import EncoderConfig, build_point_encoder, build_splat_encoder
from graphwrit3r.model.fusion import CellTokens, colocated, fuse
from graphwrit3r.model.inputs import EncoderInput, PreparedScene
from graphwrit3r.model.position_code import sinusoidal_code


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
        self.point_backbone = build_point_encoder(EncoderConfig.from_dict(config.point_encoder))
        self.splat_backbone = build_splat_encoder(EncoderConfig.from_dict(config.splat_encoder))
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


def alignment_pairs(encoded: EncodedScene) -> tuple[torch.Tensor, torch.Tensor] | None:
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
