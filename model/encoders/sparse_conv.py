"""Submanifold 3×3×3 sparse convolution by neighbour lookup on sorted int64 voxel keys.

Outputs exist only at input voxels and absent neighbours contribute nothing (spconv's
``SubMConv3d``). The weight is stored in spconv's layout ``[out, kx, ky, kz, in]`` so that
published checkpoints load unchanged. Per tap we gather the (output, input) pairs that exist
and run one matmul; every output row appears at most once per tap, so ``index_add_`` is
deterministic on every device. Taps are accumulated as spconv CPU does: centre first, then
the other 26 in row-major (dx, dy, dz) order, then the bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from graphwrit3r.model.encoders.errors import EncoderInputError

KEY_AXIS_BITS = 17  # coordinates < 2^16, shifted by +1 so the -1 neighbour stays non-negative
KEY_AXIS = 1 << KEY_AXIS_BITS
ALL_TAPS: tuple[tuple[int, int, int], ...] = tuple(
    (dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
)  # row-major, the order of the kernel's (kx, ky, kz) axes
CENTRE_TAP = ALL_TAPS.index((0, 0, 0))
NON_CENTRE_TAPS = tuple(t for t in ALL_TAPS if t != (0, 0, 0))
NON_CENTRE_TAP_INDEX = tuple(ALL_TAPS.index(t) for t in NON_CENTRE_TAPS)


def voxel_keys(grid_coord: Tensor, batch: Tensor) -> Tensor:
    """One int64 per voxel, unique per (scene, x, y, z); neighbours differ by a fixed stride."""
    g = grid_coord.long() + 1
    return ((batch.long() * KEY_AXIS + g[:, 0]) * KEY_AXIS + g[:, 1]) * KEY_AXIS + g[:, 2]


@dataclass
class NeighbourTable:
    """For each non-centre tap, the output rows and their input rows (built once per stage)."""

    num_voxels: int
    pairs: list[tuple[Tensor, Tensor]]  # aligned with NON_CENTRE_TAPS: (out_rows, in_rows)

    _concatenated: tuple[Tensor, Tensor, list[int]] | None = None

    @property
    def num_pairs(self) -> int:
        return self.num_voxels + sum(int(o.numel()) for o, _ in self.pairs)

    def concatenated(self) -> tuple[Tensor, Tensor, list[int]]:
        """(input rows, output rows, pairs per non-empty tap), all taps in tap order; cached."""
        if self._concatenated is None:
            used = [(o, i) for o, i in self.pairs if o.numel()]
            if used:
                outs, ins = zip(*used, strict=True)
                self._concatenated = (torch.cat(ins), torch.cat(outs), [int(o.numel()) for o in outs])
            else:
                empty = self.pairs[0][0].new_empty(0)
                self._concatenated = (empty, empty, [])
        return self._concatenated


DENSE_LOOKUP_MAX_CELLS = 1 << 23  # 32 MiB of int32: above this, fall back to sorted-key search
FUSED_LOOKUP_MAX_ELEMENTS = 1 << 24  # up to 64 MiB of int32 lookups at once, else one tap at a time


def build_neighbour_table(grid_coord: Tensor, batch: Tensor) -> NeighbourTable:
    """Neighbour pairs of every voxel; raises ``duplicate_voxels`` if a voxel appears twice.

    Small bounding volumes (a room at 2.5 cm is a few million cells) use a dense int32 lookup
    volume, which is several times faster than binary search; larger ones search sorted keys.
    """
    n = int(grid_coord.shape[0])
    dims = (grid_coord.max(0).values + 3).tolist()
    num_scenes = int(batch.max().item()) + 1
    if num_scenes * dims[0] * dims[1] * dims[2] <= DENSE_LOOKUP_MAX_CELLS:
        return _dense_lookup_table(grid_coord, batch, num_scenes, dims)
    return _sorted_key_table(grid_coord, batch, n)


def _duplicates_error() -> EncoderInputError:
    return EncoderInputError("duplicate_voxels", "the same voxel occurs more than once in one scene")


def _dense_lookup_table(grid_coord: Tensor, batch: Tensor, num_scenes: int, dims: list[int]) -> NeighbourTable:
    n = int(grid_coord.shape[0])
    _, sy, sz = dims
    device = grid_coord.device
    g = grid_coord.long() + 1
    flat = ((batch.long() * dims[0] + g[:, 0]) * sy + g[:, 1]) * sz + g[:, 2]
    volume = torch.full((num_scenes * dims[0] * sy * sz,), -1, dtype=torch.int32, device=device)
    rows = torch.arange(n, dtype=torch.int32, device=device)
    volume[flat] = rows
    if not bool((volume[flat] == rows).all()):
        raise _duplicates_error()
    shifts = torch.tensor([(dx * sy + dy) * sz + dz for dx, dy, dz in NON_CENTRE_TAPS], device=device)
    if n * len(NON_CENTRE_TAPS) <= FUSED_LOOKUP_MAX_ELEMENTS:
        # all taps at once: [26, N] lookups; nonzero() returns pairs grouped by tap, rows ascending
        found = volume[flat.unsqueeze(0) + shifts.unsqueeze(1)]
        tap, out_rows = (found >= 0).nonzero(as_tuple=True)
        in_rows = found[tap, out_rows].long()
        counts = torch.bincount(tap, minlength=len(NON_CENTRE_TAPS)).tolist()
        pairs = list(zip(out_rows.split(counts), in_rows.split(counts), strict=True))
        concatenated = (in_rows, out_rows, [c for c in counts if c])
        return NeighbourTable(num_voxels=n, pairs=pairs, _concatenated=concatenated)
    pairs = []
    for shift in shifts.tolist():
        found = volume[flat + shift]
        out_rows = (found >= 0).nonzero().squeeze(1)
        pairs.append((out_rows, found[out_rows].long()))
    return NeighbourTable(num_voxels=n, pairs=pairs)


def _sorted_key_table(grid_coord: Tensor, batch: Tensor, n: int) -> NeighbourTable:
    keys = voxel_keys(grid_coord, batch)
    sorted_keys, perm = torch.sort(keys)
    if n > 1 and bool((sorted_keys[1:] == sorted_keys[:-1]).any()):
        raise _duplicates_error()
    pairs = []
    for dx, dy, dz in NON_CENTRE_TAPS:
        # Sorted queries make the binary searches cache-friendly; map back through ``perm``.
        query = sorted_keys + ((dx * KEY_AXIS + dy) * KEY_AXIS + dz)
        pos = torch.searchsorted(sorted_keys, query).clamp_(max=n - 1)
        hit = (sorted_keys[pos] == query).nonzero().squeeze(1)
        pairs.append((perm[hit], perm[pos[hit]]))
    return NeighbourTable(num_voxels=n, pairs=pairs)


class SubMConv3d(nn.Module):
    """3×3×3 submanifold convolution with bias; ``weight`` is ``[out, 3, 3, 3, in]`` (x, y, z)."""

    def __init__(self, in_channels: int, out_channels: int, bias: bool = True) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.weight = nn.Parameter(torch.empty(out_channels, 3, 3, 3, in_channels))
        self.bias = nn.Parameter(torch.empty(out_channels)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Kaiming-uniform with fan_in = 27·in (what spconv computes for its layout)."""
        bound = 1.0 / math.sqrt(27 * self.in_channels)
        nn.init.uniform_(self.weight, -bound, bound)
        if self.bias is not None:
            nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, feat: Tensor, table: NeighbourTable) -> Tensor:
        # one unbind instead of 27 slices: autograd then stacks the tap gradients once
        taps = self.weight.reshape(self.out_channels, 27, self.in_channels).unbind(1)
        out = F.linear(feat, taps[CENTRE_TAP])
        if feat.device.type == "cpu":
            out = self._add_neighbours_fused(out, feat, taps, table)
        else:
            out = self._add_neighbours_per_tap(out, feat, taps, table)
        if self.bias is not None:
            out = out + self.bias.to(out.dtype)
        return out

    @staticmethod
    def _add_neighbours_per_tap(out: Tensor, feat: Tensor, taps: tuple[Tensor, ...], table: NeighbourTable) -> Tensor:
        """Accelerators: per tap the output rows are unique, so atomics cannot reorder sums."""
        for t, (out_rows, in_rows) in zip(NON_CENTRE_TAP_INDEX, table.pairs, strict=True):
            if out_rows.numel():
                contrib = F.linear(feat.index_select(0, in_rows), taps[t])
                out.index_add_(0, out_rows, contrib.to(out.dtype))
        return out

    @staticmethod
    def _add_neighbours_fused(out: Tensor, feat: Tensor, taps: tuple[Tensor, ...], table: NeighbourTable) -> Tensor:
        """CPU: one gather and one (sequential, tap-ordered) index_add for all taps."""
        in_all, out_all, sizes = table.concatenated()
        if not sizes:
            return out
        gathered = feat.index_select(0, in_all).split(sizes)
        active = [t for t, (o, _) in zip(NON_CENTRE_TAP_INDEX, table.pairs, strict=True) if o.numel()]
        needs_grad = torch.is_grad_enabled() and (feat.requires_grad or taps[0].requires_grad)
        if needs_grad or torch.is_autocast_enabled(feat.device.type):  # out= takes no part in either
            contrib = torch.cat([F.linear(x, taps[t]) for t, x in zip(active, gathered, strict=True)])
        else:
            # inference: each tap's product goes straight into its rows of one tensor, no concatenation copy
            contrib = feat.new_empty((len(in_all), taps[0].shape[0]), dtype=torch.result_type(feat, taps[0]))
            for t, x, rows in zip(active, gathered, contrib.split(sizes), strict=True):
                torch.mm(x, taps[t].t(), out=rows)
        return out.index_add_(0, out_all, contrib.to(out.dtype))

    def extra_repr(self) -> str:
        return f"{self.in_channels}, {self.out_channels}, kernel_size=3, submanifold"
