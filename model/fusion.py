"""Fusing point and splat tokens on the shared grid.

Both encoders emit tokens at the same cells of the shared grid, in lexicographic (x, y, z) order. Where both
modalities are present, a cell's token is the mean of the two; a cell that only one modality
has is dropped (it is more likely a floater or a hole than a real surface). One modality alone
passes through unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class CellTokens:
    """Tokens of one scene: ``coords`` [K, 3] (long) and ``tokens`` [K, D], coords sorted lexicographically."""

    coords: torch.Tensor
    tokens: torch.Tensor
    positions: torch.Tensor | None = None  # [K, 3] metres from the grid origin: mean of the token's voxels
    detail: torch.Tensor | None = None  # [K, C] a fine cell's own features (fine tokens; ``tokens`` is its parent's)
    voxel_cell: torch.Tensor | None = None  # [N] row of each input voxel's fine cell (fine tokens, one modality)


def cell_keys(coords: torch.Tensor) -> torch.Tensor:
    """A unique int64 per cell that sorts like lexicographic (x, y, z)."""
    c = coords.long()
    return (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]


def colocated(point: CellTokens, splat: CellTokens) -> tuple[torch.Tensor, torch.Tensor]:
    """Index pairs (into point, into splat) of cells both modalities occupy, in cell order."""
    pk, sk = cell_keys(point.coords), cell_keys(splat.coords)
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
