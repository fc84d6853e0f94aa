"""Malformed, hostile and wrong-kind inputs: each gives its typed error code, quickly, without
large allocations."""

from __future__ import annotations

import gzip
import struct

import numpy as np
import pytest

from graphwrit3r.model.io import (
    ERROR_MEANINGS,
    ReadLimits,
    ScanErrorCode,
    ScanFormatError,
    read_gaussians,
    read_point_cloud,
    read_scan,
    write_gaussians_ply,
    write_point_cloud_ply,
    write_spz,
)
from graphwrit3r.model.io.spz import SPZ_MAGIC, encode_spz_bytes

XYZ_HEADER = b"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n" \
             b"property float z\nend_header\n"


def _xyz_ply(n_declared: int, n_rows: int) -> bytes:
    return XYZ_HEADER.replace(b"{n}", str(n_declared).encode()) + np.zeros((n_rows, 3), "<f4").tobytes()


def _code(path, reader=read_scan, **limits) -> str:
    with pytest.raises(ScanFormatError) as err:
        reader(path, limits=ReadLimits(**limits) if limits else None)
    assert err.value.message and isinstance(err.value.details, dict)
    return err.value.code


def _spz_v2_payload(n: int, **fields) -> bytes:
    header = dict(magic=SPZ_MAGIC, version=2, n=n, sh=0, frac=12, flags=0)
    header.update(fields)
    return struct.pack("<IIIBBBB", header["magic"], header["version"], header["n"], header["sh"], header["frac"],
                       header["flags"], 0)


CASES: dict[str, tuple[bytes, str]] = {
    "empty_file": (b"", "unknown_format"),
    "garbage": (bytes(range(256)) * 3 + b"x", "unknown_format"),
    "text_file": (b"hello world, not a scan\n" * 10, "unknown_format"),
    "ply_no_end_header": (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "ply_header_invalid"),
    "ply_no_format": (b"ply\nelement vertex 0\nend_header\n", "ply_header_invalid"),
    "ply_bad_format": (b"ply\nformat binary_middle_endian 1.0\nelement vertex 0\nend_header\n", "ply_header_invalid"),
    "ply_bad_keyword": (b"ply\nformat ascii 1.0\nvertices 3\nend_header\n", "ply_header_invalid"),
    "ply_negative_count": (XYZ_HEADER.replace(b"{n}", b"-5"), "ply_header_invalid"),
    "ply_property_before_element": (b"ply\nformat ascii 1.0\nproperty float x\nend_header\n", "ply_header_invalid"),
    "ply_unknown_type": (XYZ_HEADER.replace(b"{n}", b"1").replace(b"float x", b"float128 x"),
                         "unsupported_property_type"),
    "ply_list_in_vertex": (b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
                           b"property float y\nproperty float z\nproperty list uchar int idx\nend_header\n"
                           + b"\x00" * 13, "unsupported_property_type"),
    "ply_truncated": (_xyz_ply(100, 60), "ply_truncated"),
    "ply_huge_declared_count": (_xyz_ply(10**12, 3), "too_many_elements"),
    "ply_count_beyond_file": (_xyz_ply(50_000_000, 3), "ply_truncated"),
    "ply_lying_count_too_small": (_xyz_ply(5, 50), "count_mismatch"),
    "ply_zero_vertices": (_xyz_ply(0, 0), "empty_scan"),
    "ply_all_nan": (XYZ_HEADER.replace(b"{n}", b"4") + np.full((4, 3), np.nan, "<f4").tobytes(), "empty_scan"),
    "ply_missing_xyz": (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
                        "missing_property"),
    "ply_no_vertex_element": (b"ply\nformat ascii 1.0\nelement thing 1\nproperty float x\nend_header\n1\n",
                              "missing_property"),
    "ply_ascii_not_numbers": (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                              b"property float z\nend_header\n1 two 3\n", "ply_body_invalid"),
    "ply_ascii_short_row": (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                            b"property float z\nend_header\n1 2 3\n4 5\n", "count_mismatch"),
    "ply_ascii_missing_rows": (b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                               b"property float z\nend_header\n1 2 3\n", "ply_truncated"),
    "ply_ascii_extra_rows": (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                             b"property float z\nend_header\n1 2 3\n4 5 6\n", "count_mismatch"),
    "ply_non_ascii_header": ("ply\nformat ascii 1.0\ncomment é\nelement vertex 0\nend_header\n".encode(),
                             "ply_header_invalid"),
    "splat_bad_size": (b"\x00" * 33 + b"\x01" * 31, "unknown_format"),  # 64 bytes of non-plausible records
    "spz_bad_version": (gzip.compress(_spz_v2_payload(1, version=9) + b"\x00" * 20), "spz_invalid"),
    "spz_truncated_payload": (gzip.compress(_spz_v2_payload(100) + b"\x00" * 50), "spz_invalid"),
    "spz_corrupt_gzip": (gzip.compress(_spz_v2_payload(2) + b"\x00" * 40)[:-12] + b"\xff" * 12, "spz_invalid"),
    "spz_bad_sh_degree": (_spz_v2_payload(1, sh=7) + b"\x00" * 30, "spz_invalid"),
    "spz_bad_fractional_bits": (gzip.compress(_spz_v2_payload(1, frac=200) + b"\x00" * 20), "spz_invalid"),
    "spz_zero_splats": (gzip.compress(_spz_v2_payload(0)), "empty_scan"),
    "spz_huge_count": (_spz_v2_payload(2**31), "too_many_elements"),
    "gzip_not_spz": (gzip.compress(b"just some text" * 100), "unknown_format"),
    "v4_toc_outside": (struct.pack("<IIIBBBBI12x", SPZ_MAGIC, 4, 1, 0, 12, 0, 5, 10_000), "spz_invalid"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_file_gives_typed_error(tmp_path, name):
    data, expected = CASES[name]
    path = tmp_path / f"{name}.bin"
    path.write_bytes(data)
    assert _code(path) == expected
    assert ScanErrorCode(expected) in ERROR_MEANINGS


def test_splat_suffix_with_bad_size(tmp_path):
    path = tmp_path / "x.splat"
    path.write_bytes(b"\x00" * 40)
    assert _code(path) == "unknown_format"  # not a multiple of 32: nothing claims it
    path2 = tmp_path / "y.bin"
    path2.write_bytes(b"\x00" * 32 * 4)  # zero scales: not plausible without the suffix
    assert _code(path2) == "unknown_format"


def test_missing_file(tmp_path):
    assert _code(tmp_path / "nope.ply") == "file_unreadable"
    assert _code(tmp_path) == "file_unreadable"


def test_file_too_large(tmp_path, make_cloud):
    write_point_cloud_ply(tmp_path / "a.ply", make_cloud(100))
    assert _code(tmp_path / "a.ply", max_file_bytes=500) == "file_too_large"


def test_element_limit(tmp_path, make_cloud):
    write_point_cloud_ply(tmp_path / "a.ply", make_cloud(100))
    assert _code(tmp_path / "a.ply", max_elements=99) == "too_many_elements"


def test_gzip_bomb(tmp_path):
    payload = _spz_v2_payload(1000) + b"\x00" * (16 << 20)  # 16 MiB of zeros compress to ~16 KiB
    path = tmp_path / "bomb.spz"
    path.write_bytes(gzip.compress(payload, compresslevel=9))
    assert path.stat().st_size < 200_000
    assert _code(path, max_decompressed_bytes=1 << 20) == "decompression_bomb"


def test_zstd_bomb(tmp_path, make_splat):
    import zstandard

    good = encode_spz_bytes(make_splat(4), 4)
    n_streams = 5
    toc_end = 32 + 16 * n_streams
    bomb = zstandard.ZstdCompressor(level=19).compress(b"\x00" * (16 << 20))
    sizes = [36, 4, 12, 12, 16]
    toc = struct.pack("<QQ", len(bomb), sizes[0])
    rest = good[toc_end:]
    offsets = np.frombuffer(good[32:toc_end], "<u8").reshape(5, 2)
    toc += good[48:toc_end]
    data = good[:32] + toc + bomb + rest[int(offsets[0, 0]):]
    path = tmp_path / "bomb4.spz"
    path.write_bytes(data)
    assert path.stat().st_size < 100_000
    assert _code(path) == "decompression_bomb"
    # a table of contents that itself claims a huge size is rejected before decompressing
    huge = bytearray(good)
    huge[8:12] = struct.pack("<I", 50_000_000)
    (tmp_path / "huge4.spz").write_bytes(bytes(huge))
    assert _code(tmp_path / "huge4.spz", max_decompressed_bytes=1 << 20) == "decompression_bomb"


def test_wrong_modality(tmp_path, make_cloud, make_splat):
    write_point_cloud_ply(tmp_path / "pc.ply", make_cloud(10))
    write_gaussians_ply(tmp_path / "g.ply", make_splat(10))
    write_spz(tmp_path / "g.spz", make_splat(10))
    assert _code(tmp_path / "pc.ply", reader=read_gaussians) == "wrong_modality"
    assert _code(tmp_path / "g.ply", reader=read_point_cloud) == "wrong_modality"
    assert _code(tmp_path / "g.spz", reader=read_point_cloud) == "wrong_modality"


def test_supersplat_inconsistent_chunks(tmp_path):
    chunk_props = [f"{a}_{b}" for a in ("min", "max") for b in "xyz"]
    chunk_props += [f"{a}_scale_{b}" for a in ("min", "max") for b in "xyz"]
    header = "ply\nformat binary_little_endian 1.0\nelement chunk 1\n"
    header += "".join(f"property float {p}\n" for p in chunk_props)
    header += "element vertex 300\n" + "".join(
        f"property uint packed_{p}\n" for p in ("position", "rotation", "scale", "color"))
    header += "end_header\n"
    path = tmp_path / "s.ply"
    path.write_bytes(header.encode() + b"\x00" * (12 * 4 + 300 * 16))
    assert _code(path) == "supersplat_invalid"




def test_every_code_has_a_meaning():
    assert set(ERROR_MEANINGS) == set(ScanErrorCode)
    assert all(len(text) > 10 for text in ERROR_MEANINGS.values())


def test_ascii_size_limit(tmp_path, make_cloud):
    write_point_cloud_ply(tmp_path / "a.ply", make_cloud(100), binary=False)
    assert _code(tmp_path / "a.ply", max_ascii_bytes=1000) == "file_too_large"
    assert len(read_scan(tmp_path / "a.ply", limits=ReadLimits(max_ascii_bytes=1 << 20))) == 100


def test_gzip_payload_bounded_by_its_header(tmp_path):
    """A header declaring 2 splats cannot make the reader inflate much more than that."""
    payload = _spz_v2_payload(2) + b"\x00" * (4 << 20)
    path = tmp_path / "lying.spz"
    path.write_bytes(gzip.compress(payload))
    assert _code(path) == "decompression_bomb"  # default limits: 4 GiB, yet refused at ~1 MiB
