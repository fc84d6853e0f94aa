"""Storage backends for the contract tests: SQLite files, and databases on the session's PostgreSQL
cluster (``postgres_url`` in tests/server/conftest.py)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest


@pytest.fixture(params=["sqlite", "postgres"])
def open_store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Callable]:
    """Opens the same store each call (a reopen is a restart); everything opened is closed after."""
    from graphwrit3r.server.storage import open_storage

    url = request.getfixturevalue("postgres_url") if request.param == "postgres" else None
    opened = []

    def open_() -> object:
        store = open_storage(url, tmp_path / "db.sqlite3")
        opened.append(store)
        return store

    yield open_
    for store in opened:
        with contextlib.suppress(Exception):  # already closed by the test
            store.close()
