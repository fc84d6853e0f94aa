"""Explicit, configurable bounds on what a reader will accept (hostile uploads must fail fast)."""

from __future__ import annotations

from dataclasses import dataclass

GIB = 1 << 30
MIB = 1 << 20


@dataclass(frozen=True)
class ReadLimits:
    """Bounds applied by every reader.

    ``max_points`` is not a rejection: beyond it the scan is voxel-downsampled to fit and the
    reduction is reported in ``ReadReport.dropped["downsampled"]``.
    """

    max_file_bytes: int = 4 * GIB
    max_elements: int = 100_000_000  # declared count of any one element / splat header
    max_points: int = 5_000_000  # after cleaning; beyond it: voxel downsampling
    max_decompressed_bytes: int = 4 * GIB  # gzip / zstd output, guards decompression bombs
    max_header_bytes: int = 1 * MIB  # PLY header (text before end_header)
    max_properties: int = 4096  # per PLY element (3DGS with degree-3 SH has 62)
    max_ascii_bytes: int = 512 * MIB  # ASCII PLY bodies are parsed in 256 KiB chunks; this bounds the parse time

    def __post_init__(self) -> None:
        for name in ("max_file_bytes", "max_elements", "max_points", "max_decompressed_bytes", "max_header_bytes",
                     "max_properties", "max_ascii_bytes"):
            if int(getattr(self, name)) <= 0:
                raise ValueError(f"ReadLimits.{name} must be positive")


DEFAULT_LIMITS = ReadLimits()
