"""PLY header parser: structure, limits, and a fuzz test (any bytes → header or ScanFormatError)."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from graphwrit3r.model.io import ReadLimits, ScanFormatError
from graphwrit3r.model.io.ply_header import PlyEncoding, parse_ply_header

GOOD = (b"ply\nformat binary_big_endian 1.0\ncomment hello\nobj_info x\nelement vertex 7\nproperty float x\n"
        b"property uchar red\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n")


def test_parses_elements_and_properties():
    h = parse_ply_header(GOOD + b"\x00" * 10)
    assert h.encoding == PlyEncoding.BINARY_BE
    assert [e.name for e in h.elements] == ["vertex", "face"]
    assert h.element("vertex").count == 7 and h.element("vertex").row_bytes() == 5
    assert h.element("face").has_lists and not h.element("vertex").has_lists
    assert h.header_bytes == len(GOOD)
    assert h.comments == ["hello", "x"]
    assert h.element("vertex").dtype(h.encoding).byteorder in (">", "|") or h.element("vertex").dtype(
        h.encoding)["x"].byteorder == ">"


def test_header_size_limit():
    padded = GOOD.replace(b"comment hello", b"comment " + b"a" * 5000)
    with pytest.raises(ScanFormatError) as err:
        parse_ply_header(padded, ReadLimits(max_header_bytes=1000))
    assert err.value.code == "ply_header_too_large" and err.value.details["limit"] == 1000


def test_property_count_limit_and_linear_time():
    """58,000 properties (a 1 MiB header) parse in well under a second; past the limit: a typed error."""
    import time

    many = b"".join(b"property float p%d\n" % i for i in range(58_000))
    data = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n" + many + b"end_header\n"
    assert len(data) > 1 << 20
    limits = ReadLimits(max_header_bytes=2 << 20, max_properties=100_000)
    started = time.process_time()
    header = parse_ply_header(data, limits)
    assert time.process_time() - started < 1.0 and len(header.elements[0].properties) == 58_000
    with pytest.raises(ScanFormatError) as err:
        parse_ply_header(data, ReadLimits(max_header_bytes=2 << 20))
    assert err.value.code == "too_many_properties" and err.value.details["limit"] == ReadLimits().max_properties


def test_end_header_inside_a_comment_is_not_the_end():
    data = GOOD.replace(b"comment hello", b"comment end_header is a word")
    assert parse_ply_header(data).header_bytes == len(data)


@pytest.mark.parametrize("bad", [b"element vertex 1 2", b"property float", b"property list float int x",
                                 b"element vertex 1\nelement vertex 2", b"format ascii 2.0",
                                 b"property float x\nproperty float x", b"element vertex 1e3"])
def test_rejects_malformed_lines(bad):
    data = b"ply\nformat ascii 1.0\nelement vertex 1\n" + bad + b"\nend_header\n"
    if bad.startswith(b"format"):
        data = b"ply\n" + bad + b"\nend_header\n"
    with pytest.raises(ScanFormatError) as err:
        parse_ply_header(data)
    assert err.value.code in ("ply_header_invalid", "unsupported_property_type")


header_line = st.one_of(
    st.sampled_from([b"format ascii 1.0", b"format binary_little_endian 1.0", b"element vertex 3",
                     b"element vertex 99999999999999999999", b"property float x", b"property list uchar int f",
                     b"property list float int f", b"comment c", b"end_header", b"element", b"property",
                     b"format", b"element face -1"]),
    st.binary(max_size=40),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(header_line, max_size=12), st.binary(max_size=64))
def test_fuzz_header_only_returns_or_raises_typed(lines, tail):
    data = b"ply\n" + b"\n".join(lines) + b"\n" + tail
    try:
        header = parse_ply_header(data, ReadLimits(max_elements=10**9))
    except ScanFormatError as exc:
        assert exc.code
    else:
        assert header.header_bytes <= len(data)
        assert all(e.count <= 10**9 for e in header.elements)
    # A hang would trip pytest-timeout; a wall-clock bound here failed on a loaded machine.


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_fuzz_arbitrary_bytes(data):
    with contextlib.suppress(ScanFormatError):
        parse_ply_header(data)
