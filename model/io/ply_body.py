"""Reading PLY element bodies into numpy structured arrays.

Binary bodies are memory-mapped on the exact byte range of each needed element (no per-row
Python, no copy until the converters read what they use), after checking the range lies inside
the file. Elements that are not needed
are skipped: fixed-size ones by arithmetic, list-bearing ones (e.g. ``face``) by walking their
length prefixes, which is only necessary when a needed element comes after them.
"""

from __future__ import annotations

import os
import re
from typing import BinaryIO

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
    offsets = binary_element_offsets(path, header, wanted, file_size)
    return {name: _read_rows(path, header.element(name), header, offset) for name, offset in offsets.items()}


def binary_element_offsets(
    path: str | os.PathLike, header: PlyHeader, wanted: set[str], file_size: int
) -> dict[str, int]:
    """Body offset of each ``wanted`` element, after checking its rows lie inside the file.

    Raises ``ply_truncated`` when the rows run past the end, ``count_mismatch`` when whole rows
    follow the last element's declared count, and refuses list properties in a wanted element.
    """
    out: dict[str, int] = {}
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
            out[element.name] = offset
            remaining.discard(element.name)
        offset += size
    return out


ASCII_CHUNK_BYTES = 1 << 18  # body text parsed per step: its lines (~8x the text) are the only transient
MIN_ASCII_ROW_BYTES_PER_VALUE = 2  # one digit and one separator (or the row's newline)


class _AsciiLines:
    """Non-blank body lines read ``chunk_bytes`` at a time, so the body is never held whole."""

    def __init__(self, f: BinaryIO, chunk_bytes: int) -> None:
        self._f = f
        self._chunk_bytes = chunk_bytes
        self._lines: list[str] = []
        self._pos = 0
        self._partial = b""
        self._eof = False

    def _fill(self) -> bool:
        """Read the next chunk of whole lines; False at end of file."""
        while self._pos >= len(self._lines) and not self._eof:
            data = self._f.read(self._chunk_bytes)
            if not data:
                self._eof = True
                data, self._partial = self._partial, b""
            else:
                data = self._partial + data
                cut = data.rfind(b"\n") + 1
                if cut == 0 and len(data) < 64 * self._chunk_bytes:
                    self._partial = data  # no newline yet: a long row spans chunks
                    continue
                data, self._partial = (data[:cut], data[cut:]) if cut else (data, b"")
            try:
                text = data.decode("ascii")
            except UnicodeDecodeError:
                raise scan_error(ScanErrorCode.PLY_BODY_INVALID, "ASCII PLY body holds non-ASCII bytes") from None
            self._lines = [line for line in text.splitlines() if line and not line.isspace()]
            self._pos = 0
        return self._pos < len(self._lines)

    def take(self, n: int) -> list[str]:
        """Up to ``n`` lines from the current chunk (fewer at a chunk or file end; empty at the end)."""
        if not self._fill():
            return []
        batch = self._lines[self._pos : self._pos + n]
        self._pos += len(batch)
        return batch

    def more(self) -> bool:
        return self._fill()


def _ascii_parse_dtype(element: PlyElement) -> np.dtype:
    """Float properties parse as themselves; integer ones as float64, then clip (tools write '255.0')."""
    return np.dtype([(p.name, "<" + (p.type_code if p.type_code[0] == "f" else "f8")) for p in element.properties])


def _parse_ascii_batch(element: PlyElement, lines: list[str], first_row: int) -> np.ndarray:
    try:
        return np.loadtxt(lines, dtype=_ascii_parse_dtype(element), comments=None, ndmin=1)
    except ValueError as exc:
        message = str(exc)
        if "columns" in message:  # numpy: "the dtype passed requires 3 columns but 4 were found at row 7"
            found = re.search(r"requires (\d+) columns but (\d+) were found at row (\d+)", message)
            details: dict[str, object] = {"element": element.name, "expected_values": len(element.properties)}
            if found:
                details.update(found_values=int(found[2]), row=first_row + int(found[3]) - 1)  # numpy counts from 1
            raise scan_error(
                ScanErrorCode.COUNT_MISMATCH,
                f"element {element.name!r}: a row has {details.get('found_values', 'a different number of')} "
                f"values where the header declares {len(element.properties)}"
                + (f" (row {details['row']}, counting from 0)" if "row" in details else ""),
                **details,
            ) from None
        raise scan_error(ScanErrorCode.PLY_BODY_INVALID, f"element {element.name!r} holds a non-numeric value",
                         element=element.name) from None


def _read_ascii_rows(element: PlyElement, lines: _AsciiLines, body_bytes: int) -> np.ndarray:
    """One element's rows, parsed a chunk at a time into a single preallocated array.

    The allocation is bounded by what the body bytes can hold, so a small file cannot claim a
    huge array; each row must hold exactly the declared number of values (else count_mismatch).
    """
    width = max(1, len(element.properties))
    # an honest row of w values takes at least 2w - 1 bytes plus its newline, so no more rows
    # than this fit; a count beyond it ends as ply_truncated after the rows that are there
    # (which may show a wrong-width row first), without allocating for the claim
    fits = (body_bytes + 1) // (MIN_ASCII_ROW_BYTES_PER_VALUE * width) + 1
    rows = np.empty(min(element.count, fits), element.dtype(PlyEncoding.ASCII))
    done = 0
    while done < element.count:
        batch = lines.take(min(element.count, len(rows)) - done) if done < len(rows) else []
        if not batch:
            raise scan_error(
                ScanErrorCode.PLY_TRUNCATED,
                f"element {element.name!r} declares {element.count} rows, only {done} lines remain",
                element=element.name, declared=element.count, available=done,
            )
        parsed = _parse_ascii_batch(element, batch, done)
        out = rows[done : done + len(batch)]
        with np.errstate(invalid="ignore", over="ignore"):
            for prop in element.properties:
                column = parsed[prop.name]
                if prop.type_code[0] in "iu":
                    info = np.iinfo(np.dtype(prop.type_code))
                    column = np.nan_to_num(np.clip(column, info.min, info.max))
                out[prop.name] = column
        done += len(batch)
    return rows


def _skip_ascii_rows(element: PlyElement, lines: _AsciiLines) -> None:
    left = element.count
    while left:
        batch = lines.take(left)
        if not batch:
            raise scan_error(
                ScanErrorCode.PLY_TRUNCATED,
                f"element {element.name!r} declares {element.count} rows, only {element.count - left} lines remain",
                element=element.name, declared=element.count, available=element.count - left,
            )
        left -= len(batch)


def read_ascii_elements(path: str | os.PathLike, header: PlyHeader, wanted: set[str], file_size: int,
                        chunk_bytes: int = ASCII_CHUNK_BYTES) -> dict[str, np.ndarray]:
    """Structured arrays for the ``wanted`` elements of an ASCII PLY body (one row per line).

    The body is read ``chunk_bytes`` at a time, so memory is the output rows plus one chunk's
    lines, not a multiple of the file size.
    """
    out: dict[str, np.ndarray] = {}
    remaining = set(wanted) & {e.name for e in header.elements}
    body_bytes = max(0, file_size - header.header_bytes)
    with open(path, "rb") as f:
        f.seek(header.header_bytes)
        lines = _AsciiLines(f, chunk_bytes)
        for index, element in enumerate(header.elements):
            if not remaining:
                break
            if element.name not in remaining:
                _skip_ascii_rows(element, lines)
                continue
            if element.has_lists:
                raise _list_in_needed(element)
            out[element.name] = _read_ascii_rows(element, lines, body_bytes)
            remaining.discard(element.name)
            if index == len(header.elements) - 1 and lines.more():
                extra = 0
                while batch := lines.take(1 << 30):
                    extra += len(batch)
                raise scan_error(
                    ScanErrorCode.COUNT_MISMATCH,
                    f"{extra} lines follow the declared {element.count} {element.name!r} rows",
                    element=element.name, declared=element.count, extra_lines=extra,
                )
    return out
