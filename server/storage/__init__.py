"""Persistence for jobs and graphs behind one Protocol: SQLite by default, PostgreSQL for replicas."""

from __future__ import annotations

from pathlib import Path

from .base import IdempotencyHit, JobRecord, Storage, UploadedFile
from .sqlite import SQLiteStorage

__all__ = ["IdempotencyHit", "JobRecord", "SQLiteStorage", "Storage", "UploadedFile", "open_storage"]


def open_storage(database_url: str | None, sqlite_path: Path) -> Storage:
    """The backend ``database_url`` names (``postgresql://...``), else SQLite at ``sqlite_path``."""
    if not database_url:
        return SQLiteStorage(sqlite_path)
    if not database_url.startswith(("postgresql://", "postgres://")):
        raise ValueError(f"unsupported database URL scheme in {database_url.split('://')[0]!r}; use postgresql://")
    try:
        from .postgres import PostgresStorage
    except ImportError as exc:
        raise RuntimeError("a PostgreSQL database needs the postgres extra: pip install 'graphwrit3r[postgres]'"
                           ) from exc
    return PostgresStorage(database_url)
