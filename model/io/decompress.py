"""Bounded decompression: output is produced in slices and stops at a byte limit.

A few KiB of gzip or zstd can expand to many GiB; decompressing blindly would exhaust memory
before any size check could run, so the limit is enforced while streaming.
"""

from __future__ import annotations

import zlib

from graphwrit3r.model.io.errors import ScanErrorCode, scan_error

GZIP_MAGIC = b"\x1f\x8b"
ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"
_SLICE = 1 << 22  # 4 MiB of output per step


def _bomb(limit: int, what: str):
    return scan_error(
        ScanErrorCode.DECOMPRESSION_BOMB,
        f"{what} data decompresses to more than the limit of {limit} bytes",
        limit=limit,
    )


def gunzip_bounded(data: bytes, limit: int, *, prefix_only: int | None = None, error: ScanErrorCode) -> bytearray:
    """Decompress a gzip member; raise ``decompression_bomb`` past ``limit`` output bytes.

    ``prefix_only`` returns as soon as that many bytes are available (used to sniff a header).
    Corrupt streams raise ``error``.
    """
    inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)
    out = bytearray()
    pending = data
    try:
        while True:
            step = _SLICE if prefix_only is None else max(1, prefix_only - len(out))
            chunk = inflater.decompress(pending, min(_SLICE, step))
            out += chunk
            if len(out) > limit:
                raise _bomb(limit, "gzip")
            if prefix_only is not None and len(out) >= prefix_only:
                return out
            pending = inflater.unconsumed_tail
            if inflater.eof:
                break
            if not pending and not chunk:
                if prefix_only is not None:
                    return out
                raise scan_error(error, "gzip stream ends early (truncated file)")
    except zlib.error as exc:
        raise scan_error(error, f"corrupt gzip stream: {exc}") from None
    return out  # no bytes() copy: at the limit that copy alone would double the peak


def unzstd_bounded(data: bytes, limit: int, *, error: ScanErrorCode) -> bytearray:
    """Decompress one zstd frame, raising ``decompression_bomb`` past ``limit`` output bytes."""
    import zstandard  # runtime dependency, imported lazily so PLY-only use stays light

    out = bytearray()
    try:
        reader = zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=False)
        with reader:
            while True:
                chunk = reader.read(min(_SLICE, limit + 1 - len(out)) or 1)
                if not chunk:
                    break
                out += chunk
                if len(out) > limit:
                    raise _bomb(limit, "zstd")
    except zstandard.ZstdError as exc:
        raise scan_error(error, f"corrupt zstd stream: {exc}") from None
    return out
