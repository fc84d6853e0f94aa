"""Where uploaded scans wait for a worker: any replica that may claim a job must be able to read them.

An upload is streamed to a local staging file first (the size cap is enforced as bytes arrive), then
handed to the store, which returns the reference kept in the job record. A worker reads it through a
local path, and the store deletes it once the job is final. The default store is a directory (on
shared storage when several replicas serve one database): staging there is already the final place,
and a reference is the file's path. An object store (S3-compatible) would upload in ``keep`` and
download to a temporary file in ``local``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from typing import Protocol


class UploadStore(Protocol):
    """Uploaded scan files, by reference. Implementations must be safe to call from several threads."""

    def staging_path(self, name: str) -> Path:
        """A local path to stream a new upload part to (``name`` is unique and filesystem-safe)."""
        ...

    def keep(self, staged: Path) -> str:
        """The staged file is complete: store it and return its reference (what the job record keeps)."""
        ...

    def local(self, ref: str) -> AbstractContextManager[Path]:
        """The upload as a local file, for as long as the context is open; FileNotFoundError if gone."""
        ...

    def exists(self, ref: str) -> bool: ...

    def delete(self, ref: str) -> None:
        """Remove the upload; a missing one is not an error (another replica may have removed it)."""
        ...


class DirectoryUploadStore:
    """Uploads as files in one directory; a reference is the file's path, as job records always held."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def staging_path(self, name: str) -> Path:
        self.root.mkdir(parents=True, exist_ok=True)
        return self.root / name

    def keep(self, staged: Path) -> str:
        return str(staged)

    @contextmanager
    def local(self, ref: str) -> Iterator[Path]:
        yield Path(ref)

    def exists(self, ref: str) -> bool:
        return Path(ref).is_file()

    def delete(self, ref: str) -> None:
        Path(ref).unlink(missing_ok=True)
