"""Reading PLY element bodies into numpy structured arrays.

Binary bodies are memory-mapped on the exact byte range of each needed element (no per-row
Python, no copy until the converters read what they use), after checking the range lies inside
the file. Elements that are not needed
are skipped: fixed-size ones by arithmetic, list-bearing ones (e.g. ``face``) by walking their
length prefixes, which is only necessary when a needed element comes after them.
"""

from __future__ import annotations

import os

import numpy as np

from graphwrit3r.model.io.errors import ScanErrorCode, scan_error
from graphwrit3r.model.io.ply_header import PlyElement, PlyEncoding, PlyHeader

MAX_WALKED_LIST_ROWS = 5_000_000  # rows of a variable-length list element we walk to skip it


def _truncated(element: str, needed: int, available: int):
    return scan_error(
        ScanErrorCode.PLY_TRUNCATED,
        f"element {element!r} needs {needed} bytes but only {max(available, 0)} remain in the file",
        element=element, bytes_needed=needed, bytes_available=max(available, 0),
    )


def _list_in_needed(element: PlyElement):
    name = next(p.name for p in element.properties if p.is_list)
    return scan_error(
        ScanErrorCode.UNSUPPORTED_PROPERTY_TYPE,
        f"element {element.name!r} has list property {name!r}; only scalar properties are supported there",
        element=element.name, property=name,
    )


def _list_element_bytes(path: str | os.PathLike, element: PlyElement, header: PlyHeader, offset: int,
                        file_size: int) -> int:
    """Byte length of a binary element with list properties, by walking its rows."""
    order = ">" if header.encoding == PlyEncoding.BINARY_BE else "<"
    props = element.properties
    if len(props) == 1:  # the common case, e.g. "property list uchar int vertex_indices"
        count_dt = np.dtype(order + props[0].list_count_code)
        item = np.dtype(props[0].type_code).itemsize
        if element.count == 0:
            return 0
        first = np.fromfile(path, count_dt, count=1, offset=offset)
        if first.size == 0:
            raise _truncated(element.name, count_dt.itemsize, file_size - offset)
        stride = count_dt.itemsize + int(first[0]) * item
        total = stride * element.count
        if offset + total <= file_size:  # uniform lists (all triangles): verify every prefix at once
            raw = np.memmap(path, np.uint8, mode="r", offset=offset, shape=(total,))
            prefixes = np.lib.stride_tricks.as_strided(raw, shape=(element.count, count_dt.itemsize),
                                                       strides=(stride, 1))
            if np.all(prefixes.copy().view(count_dt)[:, 0] == first[0]):
                return total
    if element.count > MAX_WALKED_LIST_ROWS:
        raise scan_error(
            ScanErrorCode.UNSUPPORTED_PROPERTY_TYPE,
            f"element {element.name!r} has {element.count} variable-length rows before the vertex data; "
            f"at most {MAX_WALKED_LIST_ROWS} can be skipped",
            element=element.name,
        )
    with open(path, "rb") as f:
        f.seek(offset)
        pos = 0
        buf = f.read(min(file_size - offset, 1 << 30))
        for _ in range(element.count):
            for prop in props:
                if prop.is_list:
                    cdt = np.dtype(order + prop.list_count_code)
                    if pos + cdt.itemsize > len(buf):
                        raise _truncated(element.name, pos + cdt.itemsize, len(buf))
                    n = int(np.frombuffer(buf, cdt, count=1, offset=pos)[0])
                    if n < 0:
                        raise scan_error(ScanErrorCode.COUNT_MISMATCH, f"negative list length in {element.name!r}")
                    pos += cdt.itemsize + n * np.dtype(prop.type_code).itemsize
                else:
                    pos += np.dtype(prop.type_code).itemsize
            if pos > len(buf):
                raise _truncated(element.name, pos, len(buf))
    return pos


def _read_rows(path: str | os.PathLike, element: PlyElement, header: PlyHeader, offset: int) -> np.ndarray:
    """Rows of one fixed-size element as a read-only memory map of the file, in the file's byte order.

    Nothing is copied here: the converters in ``ply_scan`` read the properties they use straight
    from the map into their output arrays (one vectorised pass each), so neither the whole body
    nor the unused properties of a 3DGS PLY (~60 of which 14 are used) are ever held in memory.
    """
    dtype = element.dtype(header.encoding)
    if element.count == 0:
        return np.empty(0, dtype)
    # asarray: a plain ndarray view, so no np.memmap subclass leaks into what is derived from it
    return np.asarray(np.memmap(path, dtype, mode="r", offset=offset, shape=(element.count,)))


def read_binary_elements(
    path: str | os.PathLike, header: PlyHeader, wanted: set[str], file_size: int
) -> dict[str, np.ndarray]:
    """Read-only structured arrays, mapped from the file in its byte order, for the ``wanted`` elements."""
    out: dict[str, np.ndarray] = {}
    offset = header.header_bytes
    remaining = set(wanted) & {e.name for e in header.elements}
    for index, element in enumerate(header.elements):
        if not remaining:
            break
        if element.has_lists:
            if element.name in remaining:
                raise _list_in_needed(element)
            offset += _list_element_bytes(path, element, header, offset, file_size)
            continue
        size = element.count * element.row_bytes()
        if offset + size > file_size:
            raise _truncated(element.name, size, file_size - offset)
        if element.name in remaining:
            excess = file_size - (offset + size)
            if index == len(header.elements) - 1 and element.row_bytes() and excess >= element.row_bytes():
                raise scan_error(
                    ScanErrorCode.COUNT_MISMATCH,
                    f"the file holds {excess} bytes after the declared {element.count} {element.name!r} rows "
                    f"(at least {excess // element.row_bytes()} more rows than declared)",
                    element=element.name, declared=element.count, excess_bytes=excess,
                )
            out[element.name] = _read_rows(path, element, header, offset)
            remaining.discard(element.name)
        offset += size
    return out


def _parse_ascii_rows(element: PlyElement, lines: list[bytes]) -> np.ndarray:
    width = len(element.properties)
    tokens = b" ".join(lines).split()
    if len(tokens) != element.count * width:
        raise scan_error(
            ScanErrorCode.COUNT_MISMATCH,
            f"element {element.name!r}: {len(tokens)} values in {len(lines)} rows, expected {width} per row",
            element=element.name,
        )
    try:
        values = np.array(tokens, dtype=np.bytes_).astype(np.float64).reshape(element.count, width)
    except ValueError:
        raise scan_error(ScanErrorCode.PLY_BODY_INVALID, f"element {element.name!r} holds a non-numeric value",
                         element=element.name) from None
    rows = np.empty(element.count, element.dtype(PlyEncoding.ASCII))
    with np.errstate(invalid="ignore", over="ignore"):
        for i, prop in enumerate(element.properties):
            column = values[:, i]
            if prop.type_code[0] in "iu":
                info = np.iinfo(np.dtype(prop.type_code))
                column = np.nan_to_num(np.clip(column, info.min, info.max))
            rows[prop.name] = column
    return rows


def read_ascii_elements(body: bytes, header: PlyHeader, wanted: set[str]) -> dict[str, np.ndarray]:
    """Structured arrays for the ``wanted`` elements of an ASCII PLY body (one row per line)."""
    lines = [line for line in body.split(b"\n") if line.strip()]
    out: dict[str, np.ndarray] = {}
    cursor = 0
    remaining = set(wanted) & {e.name for e in header.elements}
    for index, element in enumerate(header.elements):
        if not remaining:
            break
        if cursor + element.count > len(lines):
            raise scan_error(
                ScanErrorCode.PLY_TRUNCATED,
                f"element {element.name!r} declares {element.count} rows, only {len(lines) - cursor} lines remain",
                element=element.name, declared=element.count, available=len(lines) - cursor,
            )
        if element.name in remaining:
            if element.has_lists:
                raise _list_in_needed(element)
            out[element.name] = _parse_ascii_rows(element, lines[cursor : cursor + element.count])
            remaining.discard(element.name)
            if index == len(header.elements) - 1 and cursor + element.count < len(lines):
                extra = len(lines) - cursor - element.count
                raise scan_error(
                    ScanErrorCode.COUNT_MISMATCH,
                    f"{extra} lines follow the declared {element.count} {element.name!r} rows",
                    element=element.name, declared=element.count, extra_lines=extra,
                )
        cursor += element.count
    return out
