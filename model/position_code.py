"""One smooth code of bin values, shared by the bin-token embeddings and the scan tokens' positions.

``code(b)`` = [sin(2πb/p_k), cos(2πb/p_k)] with periods p_k from 2·num_bins down to 3 bins, so
nearby bins get similar codes. New models start their bin-token embeddings as this code and add
a learned projection of each scan token's (x, y, z) code to its embedding: a decoder can then find
the bins to write by comparing with what it reads, instead of learning 1,280 bins from nothing.
"""

from __future__ import annotations

import math

import torch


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
