"""PLY header parsing and validation, with no allocation proportional to declared counts.

The header is ASCII text up to ``end_header``; every count it declares is checked against
``ReadLimits`` and, for binary files, against the bytes actually present before the caller
allocates anything.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from graphwrit3r.model.io.errors import ScanErrorCode, scan_error
from graphwrit3r.model.io.limits import DEFAULT_LIMITS, ReadLimits

# PLY scalar type names (both spellings) -> numpy type code
PLY_SCALAR_TYPES: dict[str, str] = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
END_HEADER = b"end_header"
MAX_HEADER_LINES = 100_000


class PlyEncoding(StrEnum):
    ASCII = "ascii"
    BINARY_LE = "binary_little_endian"
    BINARY_BE = "binary_big_endian"


@dataclass(frozen=True)
class PlyProperty:
    name: str
    type_code: str  # numpy code of the value (or of the list items)
    list_count_code: str | None = None  # numpy code of the list length, None for scalars

    @property
    def is_list(self) -> bool:
        return self.list_count_code is not None


@dataclass
class PlyElement:
    name: str
    count: int
    properties: list[PlyProperty] = field(default_factory=list)

    @property
    def has_lists(self) -> bool:
        return any(p.is_list for p in self.properties)

    def property_names(self) -> list[str]:
        return [p.name for p in self.properties]

    def dtype(self, encoding: PlyEncoding) -> np.dtype:
        """Structured dtype of one row (scalar properties only)."""
        order = ">" if encoding == PlyEncoding.BINARY_BE else "<"
        return np.dtype([(p.name, order + p.type_code) for p in self.properties])

    def row_bytes(self) -> int:
        """Bytes per binary row; only meaningful without list properties."""
        return sum(np.dtype(p.type_code).itemsize for p in self.properties)


@dataclass
class PlyHeader:
    encoding: PlyEncoding
    elements: list[PlyElement]
    header_bytes: int  # offset of the body
    comments: list[str] = field(default_factory=list)

    def element(self, name: str) -> PlyElement | None:
        return next((e for e in self.elements if e.name == name), None)


def _invalid(message: str, **details: object):
    return scan_error(ScanErrorCode.PLY_HEADER_INVALID, message, **details)


def _find_header_end(data: bytes, limit: int) -> int:
    """Byte offset just after the ``end_header`` line terminator, or raise."""
    start = 0
    while True:
        pos = data.find(END_HEADER, start)
        if pos < 0:
            if len(data) >= limit:
                raise scan_error(ScanErrorCode.PLY_HEADER_TOO_LARGE,
                                 f"no end_header line within the header size limit of {limit} bytes", limit=limit)
            raise _invalid("no end_header line in the file")
        after = pos + len(END_HEADER)
        at_line_start = pos == 0 or data[pos - 1 : pos] in (b"\n", b"\r")
        if at_line_start:
            rest = data[after : after + 2]
            if rest.startswith(b"\r\n"):
                return after + 2
            if rest[:1] in (b"\n", b"\r"):
                return after + 1
            if len(rest) == 0:
                return after  # header only, body empty
            # trailing spaces are tolerated: "end_header  \n"
            eol = data.find(b"\n", after)
            if eol >= 0 and not data[after:eol].strip():
                return eol + 1
        start = after


def _parse_count(token: str, element: str, limits: ReadLimits) -> int:
    if not token.isdigit():  # also rejects negatives and non-ASCII digits
        raise _invalid(f"element {element!r} has a non-integer count {token!r}", element=element)
    count = int(token)
    if count > limits.max_elements:
        raise scan_error(
            ScanErrorCode.TOO_MANY_ELEMENTS,
            f"element {element!r} declares {count} rows, more than the limit of {limits.max_elements}",
            element=element, count=count, limit=limits.max_elements,
        )
    return count


def _scalar_code(type_name: str, prop: str) -> str:
    code = PLY_SCALAR_TYPES.get(type_name)
    if code is None:
        raise scan_error(
            ScanErrorCode.UNSUPPORTED_PROPERTY_TYPE, f"property {prop!r} has unknown type {type_name!r}",
            property=prop, type=type_name,
        )
    return code


def parse_ply_header(head: bytes, limits: ReadLimits = DEFAULT_LIMITS) -> PlyHeader:
    """Parse the header at the start of ``head`` (the first ``max_header_bytes`` of the file, or all of it)."""
    if not (head.startswith(b"ply\n") or head.startswith(b"ply\r\n") or head.startswith(b"ply\r")):
        raise _invalid("file does not start with the 'ply' magic line")
    end = _find_header_end(head[: limits.max_header_bytes], limits.max_header_bytes)
    try:
        text = head[:end].decode("ascii")
    except UnicodeDecodeError:
        raise _invalid("PLY header contains non-ASCII bytes") from None
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if len(lines) > MAX_HEADER_LINES:
        raise _invalid(f"PLY header has more than {MAX_HEADER_LINES} lines")
    encoding: PlyEncoding | None = None
    elements: list[PlyElement] = []
    comments: list[str] = []
    names: set[str] = set()
    property_names: set[str] = set()  # of the current element: a set keeps the parse linear
    for number, raw in enumerate(lines[1:], start=2):
        tokens = raw.split()
        if not tokens:
            continue
        keyword = tokens[0]
        if keyword in ("comment", "obj_info"):
            comments.append(raw.partition(keyword)[2].strip())
        elif keyword == "format":
            if encoding is not None or len(tokens) != 3:
                raise _invalid(f"line {number}: bad or repeated format line", line=number)
            try:
                encoding = PlyEncoding(tokens[1])
            except ValueError:
                raise _invalid(f"line {number}: unknown PLY format {tokens[1]!r}", line=number) from None
            if tokens[2] not in ("1.0", "1"):
                raise _invalid(f"line {number}: unsupported PLY version {tokens[2]!r}", line=number)
        elif keyword == "element":
            if len(tokens) != 3:
                raise _invalid(f"line {number}: element needs a name and a count", line=number)
            if tokens[1] in names:
                raise _invalid(f"line {number}: element {tokens[1]!r} declared twice", line=number)
            names.add(tokens[1])
            property_names = set()
            elements.append(PlyElement(tokens[1], _parse_count(tokens[2], tokens[1], limits)))
        elif keyword == "property":
            if not elements:
                raise _invalid(f"line {number}: property before any element", line=number)
            element = elements[-1]
            if len(tokens) == 3:
                prop = PlyProperty(tokens[2], _scalar_code(tokens[1], tokens[2]))
            elif len(tokens) == 5 and tokens[1] == "list":
                count_code = _scalar_code(tokens[2], tokens[4])
                if count_code[0] == "f":
                    raise scan_error(ScanErrorCode.UNSUPPORTED_PROPERTY_TYPE,
                                     f"list {tokens[4]!r} has a floating-point length type", property=tokens[4])
                prop = PlyProperty(tokens[4], _scalar_code(tokens[3], tokens[4]), count_code)
            else:
                raise _invalid(f"line {number}: malformed property line", line=number)
            if prop.name in property_names:
                raise _invalid(f"line {number}: property {prop.name!r} repeated in {element.name!r}", line=number)
            if len(element.properties) >= limits.max_properties:
                raise scan_error(
                    ScanErrorCode.TOO_MANY_PROPERTIES,
                    f"element {element.name!r} has more than {limits.max_properties} properties",
                    element=element.name, limit=limits.max_properties,
                )
            property_names.add(prop.name)
            element.properties.append(prop)
        elif keyword == "end_header":
            break
        else:
            raise _invalid(f"line {number}: unknown header keyword {keyword[:40]!r}", line=number)
    if encoding is None:
        raise _invalid("PLY header has no format line")
    return PlyHeader(encoding=encoding, elements=elements, header_bytes=end, comments=comments)
