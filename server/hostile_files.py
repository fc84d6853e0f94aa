"""Hostile uploads for the hardening tests: small files that cost the old readers gigabytes or minutes.

Each builder returns the file's bytes; sizes are parameters so a test can size a bomb just past
the bound it proves (the inflated size, not the file size, is what a reader must refuse).
"""

from __future__ import annotations

import struct
import zlib

SPZ_MAGIC = 0x5053474E
SPZ_V2_BYTES_PER_SPLAT = 9 + 1 + 3 + 3 + 3  # positions, alpha, colour, scale, rotation
SPZ_V4_BYTES_PER_SPLAT = 9 + 1 + 3 + 3 + 4


def _deflate_segment(data: bytes) -> bytes:
    """Raw deflate blocks for ``data`` ending on a full flush: byte-aligned and history-free, so copies concatenate."""
    deflate = zlib.compressobj(1, zlib.DEFLATED, -zlib.MAX_WBITS)
    return deflate.compress(data) + deflate.flush(zlib.Z_FULL_FLUSH)


def gzip_zeros_after(prefix: bytes, zeros: int, block: int = 1 << 20) -> bytes:
    """A valid gzip member of ``prefix`` then ``zeros`` zero bytes, built in milliseconds (one block compressed once)."""
    whole, rest = divmod(zeros, block)
    crc = zlib.crc32(prefix)
    zero_block = bytes(block)
    for _ in range(whole):
        crc = zlib.crc32(zero_block, crc)
    crc = zlib.crc32(bytes(rest), crc)
    parts = [b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\xff", _deflate_segment(prefix),
             _deflate_segment(zero_block) * whole, _deflate_segment(bytes(rest)),
             zlib.compressobj(1, zlib.DEFLATED, -zlib.MAX_WBITS).flush()]
    size = (len(prefix) + zeros) & 0xFFFFFFFF
    return b"".join(parts) + struct.pack("<II", crc & 0xFFFFFFFF, size)


def spz_gzip_bomb(inflated_bytes: int) -> bytes:
    """An SPZ v2 gzip whose header declares as many splats as ``inflated_bytes`` of zeros hold."""
    n = inflated_bytes // SPZ_V2_BYTES_PER_SPLAT
    header = struct.pack("<IIIBBBB", SPZ_MAGIC, 2, n, 0, 12, 0, 0)
    return gzip_zeros_after(header, n * SPZ_V2_BYTES_PER_SPLAT)


def spz_v4_overclaim(splats: int) -> bytes:
    """A few-KB SPZ v4 (zstd) file whose header and table of contents declare ``splats`` splats."""
    import zstandard

    sizes = [splats * 9, splats, splats * 3, splats * 3, splats * 4]
    streams = [zstandard.ZstdCompressor().compress(b"\0" * 64) for _ in sizes]
    header = struct.pack("<IIIBBBBI12x", SPZ_MAGIC, 4, splats, 0, 12, 0, len(sizes), 32)
    toc = b"".join(struct.pack("<QQ", len(c), u) for c, u in zip(streams, sizes, strict=True))
    return header + toc + b"".join(streams)


def ply_many_properties(properties: int) -> bytes:
    """A binary PLY header with ``properties`` float properties on one vertex element (a 1 MiB header is ~58,000)."""
    lines = b"".join(b"property float p%d\n" % i for i in range(properties))
    return b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n" \
        b"property float z\n" + lines + b"end_header\n" + bytes(4 * (properties + 3))


def ply_ascii_wrong_width(rows: int = 50) -> bytes:
    """An ASCII PLY whose rows have four values where the header declares three."""
    body = b"".join(b"%d 1 2 9\n" % i for i in range(rows))
    return b"ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n" \
        b"end_header\n" % rows + body


def ply_ascii_cloud(points: int, seed: int = 0) -> bytes:
    """A valid ASCII PLY point cloud with colours (about 40 bytes a row): the old reader held ~25x it."""
    import numpy as np

    rng = np.random.default_rng(seed)
    xyz = rng.random((points, 3)) * 4
    rgb = rng.integers(0, 256, (points, 3))
    rows = "".join(f"{x:.6f} {y:.6f} {z:.6f} {r} {g} {b}\n" for (x, y, z), (r, g, b) in zip(xyz, rgb, strict=True))
    header = (f"ply\nformat ascii 1.0\nelement vertex {points}\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    return (header + rows).encode()


def multipart_head(boundary: str, field: str, filename: str) -> bytes:
    """The start of a multipart body up to a file part's data, for uploads sent by hand over a socket."""
    return (f"--{boundary}\r\nContent-Disposition: form-data; name=\"{field}\"; filename=\"{filename}\"\r\n"
            "Content-Type: application/octet-stream\r\n\r\n").encode()
