"""SPZ v1–v4 round trips (within quantisation) and the real sample files' documented facts."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from graphwrit3r.model.io import ScanFormatError, read_gaussians, write_spz
from graphwrit3r.model.io.spz import decode_spz_bytes, encode_spz_bytes

SCALE_STEP = 1 / 16  # log-scale quantum


@pytest.mark.parametrize("version", [1, 2, 3, 4])
def test_round_trip_within_quantisation(tmp_path, version, make_splat, same_rotation):
    splat = make_splat(300, seed=version)
    path = tmp_path / f"s{version}.spz"
    write_spz(path, splat, version=version)
    back = read_gaussians(path)
    pos_tol = 2e-3 if version == 1 else 0.5 / (1 << 12) + 1e-6  # float16 vs 12 fractional bits
    np.testing.assert_allclose(back.xyz, splat.xyz, atol=pos_tol, rtol=1e-3 if version == 1 else 0)
    np.testing.assert_allclose(back.opacity, splat.opacity, atol=0.5 / 255 + 1e-6)
    # colour is stored as f_dc * 0.15 in 8 bits: one step is 1/(0.15*255) in f_dc, times C0 in rgb
    np.testing.assert_allclose(back.rgb, splat.rgb, atol=0.5 * 0.2821 / (0.15 * 255) + 1e-5)
    np.testing.assert_allclose(np.log(back.scale), np.log(splat.scale), atol=SCALE_STEP / 2 + 1e-5)
    min_dot = 0.999 if version >= 3 else 0.99
    assert same_rotation(back.quat, splat.quat).min() > min_dot
    assert back.report.format == "spz" and back.report.count == 300


@pytest.mark.parametrize("version", [1, 2, 3])
def test_raw_payload_equals_gzipped(version, make_splat):
    splat = make_splat(50)
    raw = decode_spz_bytes(encode_spz_bytes(splat, version, compress=False))
    zipped = decode_spz_bytes(encode_spz_bytes(splat, version))
    np.testing.assert_array_equal(raw.xyz, zipped.xyz)
    np.testing.assert_array_equal(raw.quat, zipped.quat)


@pytest.mark.parametrize("version", [2, 4])
def test_sh_bands_are_skipped(version, make_splat):
    splat = make_splat(40)
    plain = decode_spz_bytes(encode_spz_bytes(splat, version))
    with_sh = decode_spz_bytes(encode_spz_bytes(splat, version, sh_degree=3))
    np.testing.assert_array_equal(plain.xyz, with_sh.xyz)
    np.testing.assert_array_equal(plain.rgb, with_sh.rgb)


def test_extension_flag_attributes_are_read_from_the_end(make_splat):
    splat = make_splat(10)
    payload = bytearray(encode_spz_bytes(splat, 3, compress=False))
    payload[14] |= 0x2  # flags: has extensions
    extension = b"\x01\x00\xad\xbe" + b"\x04\x00\x00\x00" + b"abcd"
    patched = bytes(payload[:16]) + extension + bytes(payload[16:])
    back = decode_spz_bytes(gzip.compress(patched))
    np.testing.assert_array_equal(back.xyz, decode_spz_bytes(bytes(payload)).xyz)


def test_v4_rejects_wrong_stream_count(make_splat):
    data = bytearray(encode_spz_bytes(make_splat(5), 4))
    data[15] = 4
    with pytest.raises(ScanFormatError) as err:
        decode_spz_bytes(bytes(data))
    assert err.value.code == "spz_invalid"


def test_samples_v2_v3_v4_raw(samples):
    v2 = read_gaussians(samples / "st_minimal-v2.spz")
    assert len(v2) == 4
    np.testing.assert_allclose(v2.xyz[0], [-1, 0, -1], atol=1 / 256)
    assert v2.opacity[0] * 255 == pytest.approx(230, abs=1e-3)
    assert np.log(v2.scale[0]) == pytest.approx([-2.3125] * 3, abs=1e-5)
    v3 = read_gaussians(samples / "st_minimal-v3.spz")
    np.testing.assert_allclose(v3.xyz[0], [-1, 0, 1], atol=1 / 4096)
    assert len(v3) == 4
    v4 = read_gaussians(samples / "st_minimal-v4.spz")
    np.testing.assert_array_equal(v4.xyz, v3.xyz)
    np.testing.assert_array_equal(v4.quat, v3.quat)
    raw = read_gaussians(samples / "st_minimal-raw.spz")
    for attr in ("xyz", "rgb", "opacity", "scale", "quat"):
        np.testing.assert_array_equal(getattr(raw, attr), getattr(v2, attr))


@pytest.mark.parametrize("version", [2, 4])
def test_fractional_bits_beyond_24_are_refused_both_ways(version, make_splat):
    with pytest.raises(ValueError, match="fractional_bits"):
        encode_spz_bytes(make_splat(3), version, fractional_bits=25)
    data = bytearray(encode_spz_bytes(make_splat(3), version, compress=False))  # v4 is never gzipped
    data[13] = 200  # the fractional-bits byte of both header layouts
    with pytest.raises(ScanFormatError) as err:
        decode_spz_bytes(bytes(data))
    assert err.value.code == "spz_invalid" and "fractional bits" in str(err.value)
