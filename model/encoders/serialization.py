"""Space-filling-curve codes over voxel grid coordinates (PTv3 / Sonata serialization).

Bit layouts follow Pointcept so that orders match published models:

* ``"z"``: Morton interleave; bit i of x goes to code bit 3i+2, of y to 3i+1, of z to 3i.
* ``"hilbert"``: Skilling's transpose algorithm on (x, y, z), then Gray decoding of the
  interleaved bits (x most significant within each triple).
* ``"*-trans"``: the same curve on (y, x, z).

The scene index goes into the bits above the key: ``code = batch << 3·depth | key``, so an
argsort of the code is scene-major and a scene's points stay contiguous.
"""

from __future__ import annotations

import torch
from torch import Tensor

MAX_DEPTH = 16  # bits per axis; 3·16 + scene bits must fit in 63


def serialization_depth(grid_coord: Tensor) -> int:
    """Bits per axis, as Pointcept: bit_length(max coordinate + 1)."""
    return int(grid_coord.max().item() + 1).bit_length() if grid_coord.numel() else 1


def _spread_bits(v: Tensor, depth: int) -> Tensor:
    """Put bit i of ``v`` at bit 3i (the Morton 'part1by2')."""
    out = torch.zeros_like(v)
    for i in range(depth):
        out |= ((v >> i) & 1) << (3 * i)
    return out


def z_order_key(grid: Tensor, depth: int) -> Tensor:
    """Morton key of int64 [N, 3] coordinates (x highest within each bit triple)."""
    return (_spread_bits(grid[:, 0], depth) << 2) | (_spread_bits(grid[:, 1], depth) << 1) | _spread_bits(
        grid[:, 2], depth
    )


def hilbert_key(grid: Tensor, depth: int) -> Tensor:
    """3-D Hilbert key with ``depth`` bits per axis; equals Pointcept's ``hilbert.encode``."""
    x = [grid[:, d].clone() for d in range(3)]
    for bit in range(depth - 1, -1, -1):  # most significant bit first
        lower = (1 << bit) - 1
        for d in range(3):
            on = ((x[d] >> bit) & 1).bool()
            # bit on: invert the lower bits of axis 0; bit off: exchange lower bits of axis 0 and d.
            x0_inverted = x[0] ^ lower
            swap = (x[0] ^ x[d]) & lower
            swap = torch.where(on, torch.zeros_like(swap), swap)
            x[0] = torch.where(on, x0_inverted, x[0])
            x[d] = x[d] ^ swap
            x[0] = x[0] ^ swap
    gray = z_order_key(torch.stack(x, dim=1), depth)
    shift = 1
    while shift < 3 * depth:  # Gray -> binary: prefix XOR from the most significant bit
        gray = gray ^ (gray >> shift)
        shift <<= 1
    return gray


def _curve_key(grid: Tensor, name: str, depth: int) -> Tensor:
    if name.endswith("-trans"):
        grid = grid[:, [1, 0, 2]]
    return z_order_key(grid, depth) if name.startswith("z") else hilbert_key(grid, depth)


def serialization_codes(grid_coord: Tensor, batch: Tensor, orders: tuple[str, ...], depth: int) -> Tensor:
    """Codes [len(orders), N] int64 with the scene index above the 3·depth key bits.

    The Hilbert curve depends on ``depth``; it is computed per scene with that scene's own depth
    so that a scene gets the same order alone or in a batch. Z-order is depth-independent.
    """
    grid = grid_coord.long()
    batch = batch.long()
    codes = []
    scenes = torch.unique(batch) if any(o.startswith("hilbert") for o in orders) else None
    for name in orders:
        if name.startswith("z") or scenes is None or scenes.numel() == 1:
            key = _curve_key(grid, name, depth)
        else:
            key = torch.empty_like(batch)
            for b in scenes.tolist():
                rows = (batch == b).nonzero().squeeze(1)
                key[rows] = _curve_key(grid[rows], name, serialization_depth(grid[rows]))
        codes.append((batch << (3 * depth)) | key)
    return torch.stack(codes)


def orders_and_inverses(codes: Tensor) -> tuple[Tensor, Tensor]:
    """Argsort of each code row and its inverse permutation (codes are unique per voxel)."""
    order = torch.sort(codes, dim=1, stable=True).indices
    inverse = torch.empty_like(order)
    inverse.scatter_(1, order, torch.arange(codes.shape[1], device=codes.device).expand_as(order))
    return order, inverse
