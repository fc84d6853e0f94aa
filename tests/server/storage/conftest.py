"""Storage backends for the contract tests: SQLite files, and a throwaway PostgreSQL cluster.

The cluster comes from Debian's ``postgresql`` package: initdb and pg_ctl run as an unprivileged
user (PostgreSQL refuses root) on a free 127.0.0.1 port, once per test session; each test gets its
own database. Without initdb on the machine the PostgreSQL cases skip, saying so.
"""

from __future__ import annotations

import contextlib
import glob
import os
import pwd
import shutil
import subprocess
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from graphwrit3r.server.testing import free_port

PG_USER = "graphwrit3r-test"


def _pg_bin(name: str) -> str | None:
    found = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return found[-1] if found else shutil.which(name)


def _as_unprivileged(command: list[str]) -> list[str]:
    if os.geteuid() != 0:
        return command
    try:
        pwd.getpwnam(PG_USER)
    except KeyError:
        subprocess.run(["useradd", "--system", "--no-create-home", PG_USER], check=True)
    return ["runuser", "-u", PG_USER, "--", *command]


@pytest.fixture(scope="session")
def postgres_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """``postgresql://`` URL (without a database) of a cluster that lives for the session."""
    initdb, pg_ctl = _pg_bin("initdb"), _pg_bin("pg_ctl")
    if initdb is None or pg_ctl is None:
        pytest.skip("PostgreSQL's initdb/pg_ctl are not installed (apt-get install postgresql)")
    pytest.importorskip("psycopg", reason="the postgres extra is not installed (pip install 'graphwrit3r[postgres]')")
    root = tmp_path_factory.mktemp("pg")
    data = root / "data"
    port = free_port()
    if os.geteuid() == 0:
        _as_unprivileged(["true"])
        shutil.chown(root, PG_USER)
        for parent in root.parents:  # the postgres user must reach its directory
            if parent == Path(parent.anchor):
                break
            os.chmod(parent, os.stat(parent).st_mode | 0o711)
    subprocess.run(_as_unprivileged([initdb, "-D", str(data), "-A", "trust", "-U", "postgres", "--no-sync"]),
                   check=True, capture_output=True)
    options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=200"
    subprocess.run(_as_unprivileged([pg_ctl, "-D", str(data), "-o", options, "-l", str(root / "log"), "-w",
                                     "-t", "120", "start"]), check=True, capture_output=True)
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}"
    finally:
        subprocess.run(_as_unprivileged([pg_ctl, "-D", str(data), "-m", "immediate", "stop"]), capture_output=True)


@pytest.fixture
def postgres_url(postgres_server: str) -> str:
    """A fresh, empty database on the session's cluster."""
    import psycopg

    name = f"t_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(f"{postgres_server}/postgres", autocommit=True) as db:
        db.execute(f'CREATE DATABASE "{name}"')
    return f"{postgres_server}/{name}"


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
