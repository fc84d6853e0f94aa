"""Stream a multipart upload straight to disk, enforcing the size limit as bytes arrive.

Starlette's form parser would spool whole files before a route sees them; this reads the body
chunk by chunk, writes each scan part to its own staging file of the upload store, and stops at the
first byte over the limit. Only a complete upload is handed to the store.
"""

from __future__ import annotations

import asyncio
import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from python_multipart.multipart import MultipartParseError, MultipartParser, parse_options_header
from starlette.concurrency import run_in_threadpool
from starlette.requests import ClientDisconnect, Request

from .errors import ApiError, UploadAborted
from .storage.base import UploadedFile
from .upload_store import UploadStore

SCAN_FIELDS = ("point_cloud", "gaussians")
OPTIONS_FIELD = "options"
FLUSH_BYTES = 1 << 20
_SUFFIX = re.compile(r"^\.[A-Za-z0-9]{1,12}$")


@dataclass
class ParsedUpload:
    files: list[UploadedFile] = field(default_factory=list)
    options: bytes | None = None
    digest: str = ""  # SHA-256 over every part's name, filename and bytes: what an Idempotency-Key pins


def safe_suffix(filename: str) -> str:
    """Keep up to three plain suffixes (``.compressed.ply``) so readers can tell formats apart."""
    suffixes = [s for s in Path(filename.replace("\\", "/")).suffixes[-3:] if _SUFFIX.match(s)]
    return "".join(suffixes).lower()


class _PartSink:
    """Callbacks for python-multipart: one open file (or options buffer) per part."""

    def __init__(self, store: UploadStore, prefix: str, max_options_bytes: int) -> None:
        self.store = store
        self.prefix = prefix
        self.max_options_bytes = max_options_bytes
        self.result = ParsedUpload()
        self._header_field = b""
        self._header_value = b""
        self._headers: dict[bytes, bytes] = {}
        self._name: str | None = None
        self._file: BinaryIO | None = None
        self._upload: UploadedFile | None = None
        self._options: bytearray | None = None
        self._seen: set[str] = set()
        self._hash = hashlib.sha256()

    def callbacks(self) -> dict:
        return {
            "on_part_begin": self._part_begin,
            "on_header_field": lambda d, s, e: self._add("_header_field", d[s:e]),
            "on_header_value": lambda d, s, e: self._add("_header_value", d[s:e]),
            "on_header_end": self._header_end,
            "on_headers_finished": self._headers_finished,
            "on_part_data": self._part_data,
            "on_part_end": self._part_end,
        }

    def _add(self, attr: str, data: bytes) -> None:
        setattr(self, attr, getattr(self, attr) + data)

    def _part_begin(self) -> None:
        self._headers, self._name = {}, None

    def _header_end(self) -> None:
        self._headers[self._header_field.lower()] = self._header_value
        self._header_field, self._header_value = b"", b""

    def _headers_finished(self) -> None:
        _, params = parse_options_header(self._headers.get(b"content-disposition", b""))
        name = params.get(b"name", b"").decode("utf-8", "replace")
        if name not in (*SCAN_FIELDS, OPTIONS_FIELD):
            raise ApiError(422, "unknown_field", f"unexpected form field {name!r}",
                           {"field": name, "allowed": [*SCAN_FIELDS, OPTIONS_FIELD]})
        if name in self._seen:
            raise ApiError(422, "duplicate_field", f"form field {name!r} given twice", {"field": name})
        self._seen.add(name)
        self._name = name
        self._hash.update(b"\0part\0" + name.encode())
        if name == OPTIONS_FIELD:
            self._options = bytearray()
            return
        filename = params.get(b"filename", b"").decode("utf-8", "replace") or name
        self._hash.update(b"\0filename\0" + filename.encode("utf-8", "replace"))
        path = self.store.staging_path(f"{self.prefix}-{name}{safe_suffix(filename)}")
        self._file = open(path, "wb")  # noqa: SIM115 - closed in _part_end / close()
        self._upload = UploadedFile(modality=name, path=str(path), filename=filename[:256], size=0)  # type: ignore[arg-type]

    def _part_data(self, data: bytes, start: int, end: int) -> None:
        if self._name != OPTIONS_FIELD:
            self._hash.update(data[start:end])
        if self._options is not None:
            self._options += data[start:end]
            if len(self._options) > self.max_options_bytes:
                raise ApiError(413, "options_too_large", f"options exceed {self.max_options_bytes} bytes")
        elif self._file is not None and self._upload is not None:
            self._file.write(data[start:end])
            self._upload.size += end - start

    def _part_end(self) -> None:
        if self._options is not None:
            self.result.options = bytes(self._options)
            self._options = None
        if self._file is not None and self._upload is not None:
            self._file.close()
            self.result.files.append(self._upload)
            self._file, self._upload = None, None

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def written_paths(self) -> list[Path]:
        paths = [Path(f.path) for f in self.result.files]
        if self._upload is not None:
            paths.append(Path(self._upload.path))
        return paths


async def _chunks(request: Request, idle_timeout_s: float):
    """The body's chunks; 408 ``body_timeout`` when the next one takes longer than ``idle_timeout_s``.

    Uvicorn has no body-read timeout of its own, so a client that stops sending would otherwise
    hold the connection (and its partial file) for ever.
    """
    stream = request.stream().__aiter__()
    while True:
        try:
            yield await asyncio.wait_for(anext(stream), idle_timeout_s)
        except StopAsyncIteration:
            return
        except TimeoutError:
            raise ApiError(408, "body_timeout", f"no upload data arrived for {idle_timeout_s:g} s; the upload was "
                           "cut off", {"body_timeout_s": idle_timeout_s},
                           headers={"Connection": "close"}) from None


async def receive_upload(
    request: Request, store: UploadStore, prefix: str, max_bytes: int, max_options_bytes: int,
    body_timeout_s: float = 60.0,
) -> ParsedUpload:
    """Parse ``multipart/form-data`` from the request stream; 413 as soon as ``max_bytes`` is passed.

    A client that disconnects raises :class:`UploadAborted`; one that stalls for ``body_timeout_s``
    gets 408 ``body_timeout``. Either way the partial files are removed. The files' ``path`` are the
    store's references.
    """
    content_type, params = parse_options_header(request.headers.get("content-type", ""))
    if content_type != b"multipart/form-data" or not params.get(b"boundary"):
        raise ApiError(415, "unsupported_media_type", "send the scans as multipart/form-data",
                       {"content_type": request.headers.get("content-type", "")})
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > max_bytes:
        raise ApiError(413, "file_too_large", f"upload of {declared} bytes exceeds the {max_bytes}-byte limit",
                       {"limit_bytes": max_bytes, "content_length": int(declared)})
    sink = _PartSink(store, prefix, max_options_bytes)
    parser = MultipartParser(params[b"boundary"], sink.callbacks())
    received, pending = 0, bytearray()
    try:
        async for chunk in _chunks(request, body_timeout_s):
            received += len(chunk)
            if received > max_bytes:
                raise ApiError(413, "file_too_large", f"upload exceeds the {max_bytes}-byte limit",
                               {"limit_bytes": max_bytes})
            pending += chunk
            if len(pending) >= FLUSH_BYTES:
                await run_in_threadpool(parser.write, bytes(pending))
                pending.clear()
        if pending:
            await run_in_threadpool(parser.write, bytes(pending))
        parser.finalize()
        if sink._name is not None and sink._file is not None:
            raise ApiError(422, "malformed_multipart", "the multipart body ended inside a part")
        sink.result.digest = sink._hash.hexdigest()
        await run_in_threadpool(_keep_all, store, sink.result.files)
    except MultipartParseError as exc:
        sink.close()
        _remove(sink.written_paths())
        raise ApiError(422, "malformed_multipart", f"could not parse the multipart body: {exc}") from None
    except ClientDisconnect:
        sink.close()
        _remove(sink.written_paths())
        raise UploadAborted(received) from None
    except BaseException:
        sink.close()
        _remove(sink.written_paths())
        raise
    return sink.result


def _keep_all(store: UploadStore, files: list[UploadedFile]) -> None:
    """Hand every staged part to the store; on a failure, what was stored already is deleted again."""
    kept: list[str] = []
    try:
        for upload in files:
            ref = store.keep(Path(upload.path))
            if ref != upload.path:
                kept.append(ref)
            upload.path = ref
    except BaseException:
        for ref in kept:
            store.delete(ref)
        raise


def _remove(paths: list[Path]) -> None:
    for path in paths:
        path.unlink(missing_ok=True)
