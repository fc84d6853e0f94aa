"""Niantic ``.spz`` splats, versions 1–4.

v1–v3: one gzip stream (raw, un-gzipped payloads are accepted too) holding a 16-byte header
then, attribute by attribute, positions (v1: float16, v2+: 24-bit fixed point), alphas, colours,
scales, rotations (v1/v2: x, y, z bytes with w ≥ 0 derived; v3: "smallest three" in 32 bits)
and SH coefficients. v4: a plain 32-byte header, a table of contents (compressed and
uncompressed size, u64 each) and one zstd stream per attribute, in the same order.

Frame: SPZ is nominally right-up-back (RUB). Nothing in the file says what frame the writer
actually used, so positions and rotations are returned exactly as stored; callers that know
the source convention convert themselves. SH bands above degree 0 are skipped.
"""

from __future__ import annotations

import gzip
import os
import struct

import numpy as np

from graphwrit3r.model.io.decompress import GZIP_MAGIC, gunzip_bounded, unzstd_bounded
from graphwrit3r.model.io.errors import ScanErrorCode, scan_error
from graphwrit3r.model.io.limits import DEFAULT_LIMITS, ReadLimits
from graphwrit3r.model.io.splat_math import SH_C0, dc_to_rgb, normalize_quat, rgb_to_dc
from graphwrit3r.model.io.types import GaussianSplat, ReadReport

SPZ_MAGIC = 0x5053474E  # "NGSP" little-endian
SPZ_MAGIC_BYTES = struct.pack("<I", SPZ_MAGIC)
COLOR_SCALE = 0.15
SQRT1_2 = np.float32(0.7071067811865476)
SH_DIM_FOR_DEGREE = {0: 0, 1: 3, 2: 8, 3: 15, 4: 24}
FLAG_ANTIALIASED = 0x1
FLAG_HAS_EXTENSIONS = 0x2
V4_HEADER = 32
LEGACY_HEADER = 16
EXTENSION_SLACK = 1 << 20  # bytes allowed beyond the declared attributes (extension records)
# for each index of the largest quaternion component, the other three in ascending order
_OTHERS = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]], np.int64)

_bad = ScanErrorCode.SPZ_INVALID
MAX_FRACTIONAL_BITS = 24


def _attribute_sizes(n: int, version: int, sh_degree: int) -> list[int]:
    """Byte sizes of positions, alphas, colours, scales, rotations[, sh] for ``n`` splats."""
    sizes = [n * (6 if version == 1 else 9), n, n * 3, n * 3, n * (4 if version >= 3 else 3)]
    if SH_DIM_FOR_DEGREE[sh_degree]:
        sizes.append(n * SH_DIM_FOR_DEGREE[sh_degree] * 3)
    return sizes


def _check_header(n: int, version: int, sh_degree: int, fractional_bits: int, limits: ReadLimits) -> None:
    if version not in (1, 2, 3, 4):
        raise scan_error(_bad, f"unsupported SPZ version {version}", version=version)
    if version >= 2 and fractional_bits > MAX_FRACTIONAL_BITS:  # a corrupt byte; 2**200 would overflow to inf
        raise scan_error(_bad, f"SPZ header declares {fractional_bits} fractional bits; 24-bit fixed-point positions"
                         f" allow at most {MAX_FRACTIONAL_BITS}", fractional_bits=fractional_bits)
    if sh_degree not in SH_DIM_FOR_DEGREE:
        raise scan_error(_bad, f"unsupported SPZ SH degree {sh_degree}", sh_degree=sh_degree)
    if n > limits.max_elements:
        raise scan_error(ScanErrorCode.TOO_MANY_ELEMENTS, f"{n} splats exceed the limit of {limits.max_elements}",
                         count=n, limit=limits.max_elements)
    if n == 0:
        raise scan_error(ScanErrorCode.EMPTY_SCAN, "the SPZ header declares 0 splats")


# ---------------------------------------------------------------- decoding


def _decode_positions(raw: np.ndarray, n: int, version: int, fractional_bits: int) -> np.ndarray:
    if version == 1:
        return raw.view("<f2").reshape(n, 3).astype(np.float32)
    b = raw.reshape(n * 3, 3).astype(np.int32)
    fixed = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
    fixed = (fixed ^ 0x800000) - 0x800000  # sign-extend 24 bits
    return (fixed.astype(np.float32) / np.float32(1 << fractional_bits)).reshape(n, 3)


def _decode_rotations(raw: np.ndarray, n: int, version: int) -> np.ndarray:
    """Stored x, y, z, w → our (w, x, y, z)."""
    if version >= 3:
        comp = raw.reshape(n, 4).astype(np.uint32)
        comp = comp[:, 0] | (comp[:, 1] << 8) | (comp[:, 2] << 16) | (comp[:, 3] << 24)
        largest = (comp >> 30).astype(np.int64)
        xyzw = np.zeros((n, 4), np.float32)
        rows = np.arange(n)
        for k in range(3):  # k-th other component sits in bits (2 - k) * 10 ..
            part = comp >> np.uint32((2 - k) * 10)
            mag = (part & np.uint32(511)).astype(np.float32) * (SQRT1_2 / np.float32(511))
            neg = (part >> np.uint32(9)) & np.uint32(1)
            xyzw[rows, _OTHERS[largest, k]] = np.where(neg == 1, -mag, mag)
        xyzw[rows, largest] = np.sqrt(np.maximum(0.0, 1.0 - np.sum(xyzw * xyzw, axis=1)))
    else:
        xyz = raw.reshape(n, 3).astype(np.float32) / np.float32(127.5) - np.float32(1.0)
        w = np.sqrt(np.maximum(0.0, 1.0 - np.sum(xyz * xyz, axis=1)))
        xyzw = np.concatenate([xyz, w[:, None].astype(np.float32)], axis=1)
    return xyzw[:, [3, 0, 1, 2]]


def _decode_attributes(parts: list[np.ndarray], n: int, version: int, fractional_bits: int) -> GaussianSplat:
    pos, alpha, color, scale, rot = parts[:5]
    quat, n_degenerate = normalize_quat(_decode_rotations(rot, n, version))
    f_dc = (color.reshape(n, 3).astype(np.float32) / np.float32(255.0) - np.float32(0.5)) / np.float32(COLOR_SCALE)
    splat = GaussianSplat(
        xyz=_decode_positions(pos, n, version, fractional_bits),
        rgb=dc_to_rgb(f_dc),
        opacity=alpha.astype(np.float32) / np.float32(255.0),
        scale=np.exp(scale.reshape(n, 3).astype(np.float32) / np.float32(16.0) - np.float32(10.0)),
        quat=quat,
        report=ReadReport(format="spz", count=n, kept=n),
    )
    splat.report.notes.append(f"spz v{version}; positions as stored (nominally right-up-back)")
    if n_degenerate:
        splat.report.notes.append(f"{n_degenerate} zero-length rotations replaced by identity")
    return splat


def _split(body: np.ndarray, sizes: list[int]) -> list[np.ndarray]:
    offsets = np.cumsum([0, *sizes])
    return [body[offsets[i] : offsets[i + 1]] for i in range(len(sizes))]


def _decode_legacy_payload(payload: bytes, limits: ReadLimits) -> GaussianSplat:
    if len(payload) < LEGACY_HEADER:
        raise scan_error(_bad, "SPZ payload shorter than its 16-byte header", size=len(payload))
    magic, version, n, sh_degree, frac, flags, _ = struct.unpack_from("<IIIBBBB", payload)
    if magic != SPZ_MAGIC:
        raise scan_error(_bad, "SPZ payload does not start with the NGSP magic")
    if version == 4:
        raise scan_error(_bad, "SPZ v4 must not be wrapped in gzip")
    _check_header(n, version, sh_degree, frac, limits)
    sizes = _attribute_sizes(n, version, sh_degree)
    need = sum(sizes)
    have = len(payload) - LEGACY_HEADER
    if have < need:
        raise scan_error(_bad, f"SPZ payload holds {have} attribute bytes, {n} splats need {need}",
                         declared=n, bytes_needed=need, bytes_available=have)
    body = np.frombuffer(payload, np.uint8)
    # extensions (flag 0x2) sit between header and attributes; attributes are the last `need` bytes
    start = len(payload) - need if flags & FLAG_HAS_EXTENSIONS else LEGACY_HEADER
    splat = _decode_attributes(_split(body[start : start + need], sizes), n, version, frac)
    if not flags & FLAG_HAS_EXTENSIONS and have > need:
        splat.report.notes.append(f"{have - need} trailing bytes ignored")
    return splat


def _decode_v4(data: bytes, limits: ReadLimits) -> GaussianSplat:
    if len(data) < V4_HEADER:
        raise scan_error(_bad, "SPZ v4 file shorter than its 32-byte header", size=len(data))
    magic, version, n, sh_degree, frac, _flags, num_streams, toc = struct.unpack_from("<IIIBBBBI", data)
    _check_header(n, version, sh_degree, frac, limits)
    sizes = _attribute_sizes(n, 4, sh_degree)
    if num_streams != len(sizes):
        raise scan_error(_bad, f"SPZ v4 declares {num_streams} streams, expected {len(sizes)}",
                         num_streams=num_streams)
    if sum(sizes) > limits.max_decompressed_bytes:
        raise scan_error(ScanErrorCode.DECOMPRESSION_BOMB,
                         f"{n} splats would decompress to {sum(sizes)} bytes, over the limit",
                         limit=limits.max_decompressed_bytes)
    toc_end = toc + 16 * num_streams
    if toc < V4_HEADER or toc_end > len(data):
        raise scan_error(_bad, f"SPZ v4 table of contents at {toc} lies outside the file", toc_offset=toc)
    entries = np.frombuffer(data, "<u8", count=2 * num_streams, offset=toc).reshape(num_streams, 2)
    cursor = toc_end
    parts: list[np.ndarray] = []
    for i, ((compressed, uncompressed), expected) in enumerate(zip(entries.tolist(), sizes, strict=True)):
        if uncompressed != expected:
            raise scan_error(_bad, f"SPZ v4 stream {i} declares {uncompressed} bytes, {n} splats need {expected}",
                             stream=i)
        if cursor + compressed > len(data):
            raise scan_error(_bad, f"SPZ v4 stream {i} runs past the end of the file", stream=i)
        raw = unzstd_bounded(data[cursor : cursor + compressed], expected, error=_bad)
        if len(raw) != expected:
            raise scan_error(_bad, f"SPZ v4 stream {i} decompressed to {len(raw)} bytes, expected {expected}",
                             stream=i)
        parts.append(np.frombuffer(raw, np.uint8))
        cursor += compressed
    return _decode_attributes(parts, n, 4, frac)


def _payload_limit(head: bytes, limits: ReadLimits) -> int:
    """Decompression limit implied by the header: the attributes it declares plus room for
    extensions, so a tiny file claiming 4 splats cannot make us inflate gigabytes."""
    if len(head) < LEGACY_HEADER:
        return limits.max_decompressed_bytes  # too short: decoding reports the real problem
    magic, version, n, sh_degree = struct.unpack_from("<IIIB", head)
    if magic != SPZ_MAGIC or version not in (1, 2, 3) or sh_degree not in SH_DIM_FOR_DEGREE:
        return min(limits.max_decompressed_bytes, 1 << 20)  # enough to reach the header check
    declared = LEGACY_HEADER + sum(_attribute_sizes(n, version, sh_degree))
    return min(limits.max_decompressed_bytes, declared + EXTENSION_SLACK)


def decode_spz_bytes(data: bytes, limits: ReadLimits = DEFAULT_LIMITS) -> GaussianSplat:
    """Decode any SPZ version from the file's bytes (uncleaned; see ``clean.py``)."""
    if data[:2] == GZIP_MAGIC:
        head = gunzip_bounded(data, limits.max_decompressed_bytes, prefix_only=LEGACY_HEADER, error=_bad)
        return _decode_legacy_payload(gunzip_bounded(data, _payload_limit(head, limits), error=_bad), limits)
    if data[:4] != SPZ_MAGIC_BYTES or len(data) < 8:
        raise scan_error(_bad, "not an SPZ file (no gzip header and no NGSP magic)")
    if struct.unpack_from("<I", data, 4)[0] == 4:
        return _decode_v4(data, limits)
    return _decode_legacy_payload(data, limits)


# ---------------------------------------------------------------- encoding


def _encode_rotations(quat_wxyz: np.ndarray, version: int) -> np.ndarray:
    q, _ = normalize_quat(quat_wxyz)
    xyzw = q[:, [1, 2, 3, 0]].astype(np.float64)
    n = xyzw.shape[0]
    if version < 3:
        xyzw = np.where(xyzw[:, 3:4] < 0, -xyzw, xyzw)
        return np.clip(np.rint(xyzw[:, :3] * 127.5 + 127.5), 0, 255).astype(np.uint8)
    rows = np.arange(n)
    largest = np.argmax(np.abs(xyzw), axis=1)
    negate = xyzw[rows, largest] < 0
    comp = largest.astype(np.uint32)
    for k in range(3):
        value = xyzw[rows, _OTHERS[largest, k]]
        negbit = ((value < 0) ^ negate).astype(np.uint32)
        mag = np.clip(np.floor(511.0 * np.abs(value) / float(SQRT1_2) + 0.5), 0, 511).astype(np.uint32)
        comp = (comp << np.uint32(10)) | (negbit << np.uint32(9)) | mag
    return comp.astype("<u4").view(np.uint8).reshape(n, 4)


def _encode_positions(xyz: np.ndarray, version: int, fractional_bits: int) -> np.ndarray:
    if version == 1:
        return np.asarray(xyz, "<f2").view(np.uint8).reshape(-1)
    fixed = np.rint(np.asarray(xyz, np.float64) * (1 << fractional_bits)).astype(np.int64).reshape(-1)
    if fixed.size and (fixed.min() < -(1 << 23) or fixed.max() >= (1 << 23)):
        raise ValueError("positions out of range for 24-bit fixed point; lower fractional_bits")
    u = (fixed & 0xFFFFFF).astype(np.uint32)
    return np.stack([u & 0xFF, (u >> 8) & 0xFF, (u >> 16) & 0xFF], axis=1).astype(np.uint8).reshape(-1)


def encode_spz_attributes(splat: GaussianSplat, version: int, fractional_bits: int, sh_degree: int) -> list[bytes]:
    """Attribute blocks in file order: positions, alphas, colours, scales, rotations[, sh (all zero)]."""
    n = len(splat)
    colors = rgb_to_dc(splat.rgb) * (COLOR_SCALE * 255.0) + 127.5
    with np.errstate(divide="ignore"):
        log_scale = np.log(np.asarray(splat.scale, np.float64))
    blocks = [
        _encode_positions(splat.xyz, version, fractional_bits),
        np.clip(np.rint(np.asarray(splat.opacity, np.float64) * 255.0), 0, 255).astype(np.uint8),
        np.clip(np.rint(colors), 0, 255).astype(np.uint8).reshape(-1),
        np.clip(np.rint((log_scale + 10.0) * 16.0), 0, 255).astype(np.uint8).reshape(-1),
        _encode_rotations(splat.quat, version).reshape(-1),
    ]
    if SH_DIM_FOR_DEGREE[sh_degree]:
        blocks.append(np.full(n * SH_DIM_FOR_DEGREE[sh_degree] * 3, 128, np.uint8))
    return [b.tobytes() for b in blocks]


def encode_spz_bytes(
    splat: GaussianSplat, version: int = 2, *, fractional_bits: int = 12, sh_degree: int = 0, compress: bool = True
) -> bytes:
    """The bytes of an SPZ file. ``compress=False`` gives the raw (un-gzipped) v1–v3 payload."""
    if version not in (1, 2, 3, 4):
        raise ValueError("SPZ version must be 1, 2, 3 or 4")
    if not 0 <= fractional_bits <= MAX_FRACTIONAL_BITS:
        raise ValueError(f"fractional_bits must be 0..{MAX_FRACTIONAL_BITS} (positions are 24-bit fixed point)")
    if sh_degree not in SH_DIM_FOR_DEGREE:
        raise ValueError("sh_degree must be 0..4")
    n = len(splat)
    blocks = encode_spz_attributes(splat, version, fractional_bits, sh_degree)
    if version == 4:
        import zstandard

        streams = [zstandard.ZstdCompressor().compress(b) for b in blocks]
        header = struct.pack("<IIIBBBBI12x", SPZ_MAGIC, 4, n, sh_degree, fractional_bits, 0, len(streams), V4_HEADER)
        toc = b"".join(struct.pack("<QQ", len(c), len(b)) for c, b in zip(streams, blocks, strict=True))
        return header + toc + b"".join(streams)
    header = struct.pack("<IIIBBBB", SPZ_MAGIC, version, n, sh_degree, fractional_bits, 0, 0)
    payload = header + b"".join(blocks)
    return gzip.compress(payload, mtime=0) if compress else payload


def write_spz(
    path: str | os.PathLike, splat: GaussianSplat, version: int = 2, *, fractional_bits: int = 12,
    sh_degree: int = 0, compress: bool = True,
) -> None:
    """Write ``splat`` as ``.spz`` (v1–v3 gzip unless ``compress=False``; v4 zstd multi-stream).

    Positions are written as given (no frame conversion); higher SH bands are written as zero.
    """
    with open(path, "wb") as f:
        f.write(encode_spz_bytes(splat, version, fractional_bits=fractional_bits, sh_degree=sh_degree,
                                 compress=compress))


__all__ = ["SH_C0", "decode_spz_bytes", "encode_spz_bytes", "write_spz"]
