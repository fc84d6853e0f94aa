"""Fixtures: a real ``graphwrit3r serve`` process on 127.0.0.1 with the tiny random checkpoint, and scans.

Each server fixture starts one uvicorn process on a free loopback port, waits for /readyz, and
terminates it at the end. Options keep decoding short so the whole suite stays fast.
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import signal
import subprocess
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import httpx
import numpy as np
import pytest

from graphwrit3r.clients.local_server import LocalServer, ThreadedServer, free_port
from graphwrit3r.model import DecodeEvent, GenerationCancelled
from graphwrit3r.model.io import (
    GaussianSplat,
    PointCloud,
    write_gaussians_ply,
    write_point_cloud_ply,
    write_splat_file,
    write_spz,
)
from graphwrit3r.schemas.graph import ModelInfo, Relationship, SceneGraph, SceneObject
from graphwrit3r.server.app import create_app
from graphwrit3r.server.settings import ServerSettings

SAMPLES = Path(__file__).resolve().parents[3] / "shared" / "samples" / "splats"
MAIN_SERVER_ENV = {
    "GRAPHWRIT3R_MAX_BATCH": "2",
    "GRAPHWRIT3R_MAX_UPLOAD_BYTES": str(4 << 20),
    "GRAPHWRIT3R_MAX_IMPORT_BYTES": str(1 << 20),
}
FAST_OPTIONS = '{"max_objects": 2, "max_relationships": 2, "max_new_tokens": 96, "seed": 0}'


@pytest.fixture(scope="session")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

    return make_random_checkpoint(tmp_path_factory.mktemp("ckpt") / "tiny")


@pytest.fixture(scope="session")
def server(checkpoint: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[LocalServer]:
    """The default server, shared by the tests that need no special settings."""
    proc = start_server(checkpoint, tmp_path_factory.mktemp("server-data"), MAIN_SERVER_ENV)
    yield proc
    assert proc.stop() in (0, -signal.SIGTERM)  # uvicorn re-raises SIGTERM after a clean shutdown
    assert "server stopped" in proc.log()


def _room(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    xyz = rng.random((n, 3), dtype=np.float32) * np.array([4, 3, 2.5], dtype=np.float32)
    return xyz, rng.random((n, 3), dtype=np.float32)


def small_cloud(n: int = 1500, seed: int = 0) -> PointCloud:
    xyz, rgb = _room(n, seed)
    return PointCloud(xyz=xyz, rgb=rgb)


def small_splats(n: int = 800, seed: int = 1) -> GaussianSplat:
    xyz, rgb = _room(n, seed)
    rng = np.random.default_rng(seed + 100)
    quat = rng.normal(size=(n, 4)).astype(np.float32)
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return GaussianSplat(
        xyz=xyz, rgb=rgb, opacity=rng.uniform(0.2, 1.0, n).astype(np.float32),
        scale=rng.uniform(0.005, 0.05, (n, 3)).astype(np.float32), quat=quat,
    )


@pytest.fixture(scope="session")
def scans(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[str, Path]]:
    """Format name -> (upload field, file) for every format the readers accept."""
    root = tmp_path_factory.mktemp("scans")
    cloud, splats = small_cloud(), small_splats()
    files: dict[str, tuple[str, Path]] = {
        "ply_binary": ("point_cloud", root / "room.ply"),
        "ply_ascii": ("point_cloud", root / "room_ascii.ply"),
        "ply_3dgs": ("gaussians", root / "room.3dgs.ply"),
        "splat": ("gaussians", root / "room.splat"),
        "spz": ("gaussians", root / "room.spz"),
    }
    write_point_cloud_ply(files["ply_binary"][1], cloud)
    write_point_cloud_ply(files["ply_ascii"][1], cloud, binary=False)
    write_gaussians_ply(files["ply_3dgs"][1], splats)
    write_splat_file(files["splat"][1], splats)
    write_spz(files["spz"][1], splats)
    supersplat = SAMPLES / "pc_engine_test.compressed.ply"
    if supersplat.is_file():
        files["ply_supersplat"] = ("gaussians", supersplat)
    return files


def upload(client: httpx.Client, parts: dict[str, Path], options: str | None = FAST_OPTIONS,
           wait: bool = False, **kwargs) -> httpx.Response:
    files: dict[str, tuple] = {name: (path.name, path.read_bytes(), "application/octet-stream")
                               for name, path in parts.items()}
    if options is not None:
        files["options"] = (None, options, "application/json")
    return client.post("/v1/scene-graphs", params={"wait": "true"} if wait else None, files=files, **kwargs)


def wait_for_job(client: httpx.Client, job_id: str, timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{job_id}").json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not finished in {timeout} s")


def assert_error(response: httpx.Response, status: int, code: str | None = None) -> dict:
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body) == {"error"} and {"code", "message", "details"} <= set(body["error"])
    if code is not None:
        assert body["error"]["code"] == code, body
    return body["error"]


class ControlledModel:
    """Implements the server's model protocol; each decode waits for ``release`` (or ``should_stop``).

    Lets tests hold jobs running on purpose (queue full, cancellation, timeouts, shutdown).
    """

    info = ModelInfo(name="controlled-fake", version="1")

    def __init__(self, blocking: bool = False, batching: bool = False) -> None:
        self.release = threading.Event()
        if not blocking:
            self.release.set()
        self.started = threading.Event()
        self.batches: list[int] = []
        if batching:
            self.generate_batch = self._generate_batch

    def warmup(self) -> None:
        pass

    def _graph(self, inputs) -> SceneGraph:
        objects = [SceneObject(id=0, label="floor", center=(1, 1, 0), size=(3, 3, 0.1), yaw=0.0),
                   SceneObject(id=1, label="chair", center=(1, 1, 0.5), size=(0.5, 0.5, 1.0), yaw=0.0)]
        rel = Relationship(subject=1, predicate="standing on", object=0)
        return SceneGraph(model=self.info, inputs=inputs or [], objects=objects, relationships=[rel])

    def stream(self, point_cloud=None, gaussians=None, options=None, inputs=None, should_stop=None):
        yield DecodeEvent("stage", {"stage": "encode"})
        yield DecodeEvent("stage", {"stage": "decode"})
        self.started.set()
        while not self.release.wait(0.01):
            if should_stop is not None and should_stop():
                raise GenerationCancelled("stopped")
        graph = self._graph(inputs)
        for tokens, obj in enumerate(graph.objects):
            yield DecodeEvent("progress", {"tokens": 10 * (tokens + 1)})
            yield DecodeEvent("object", {"object": obj.model_dump(mode="json")})
        for rel in graph.relationships:
            yield DecodeEvent("relationship", {"relationship": rel.model_dump(mode="json")})
        yield DecodeEvent("graph", {"graph": graph.model_dump(mode="json")})

    def _generate_batch(self, requests, should_stop=None):
        self.batches.append(len(requests))
        self.started.set()
        while not self.release.wait(0.01):
            if should_stop is not None and should_stop():
                raise GenerationCancelled("stopped")
        return [self._graph(r.get("inputs")) for r in requests]


def start_server(checkpoint: Path, data_dir: Path, env: dict[str, str] | None = None) -> LocalServer:
    """``graphwrit3r serve`` on ``checkpoint`` as its own process; a short shutdown grace keeps tests quick."""
    return LocalServer(checkpoint, data_dir=data_dir, env={"GRAPHWRIT3R_SHUTDOWN_GRACE_S": "5", **(env or {})}).start()


def threaded_app(tmp_path: Path, model, **settings):
    """A real uvicorn (in a thread) serving ``model`` with these settings; use as a context manager."""
    config = ServerSettings(data_dir=tmp_path, **settings)
    return ThreadedServer(create_app(config, model=model))


@pytest.fixture(scope="session")
def api() -> SimpleNamespace:
    """The helpers above, for test modules (conftest is not importable under --import-mode=importlib)."""
    return SimpleNamespace(upload=upload, wait_for_job=wait_for_job, assert_error=assert_error,
                           fast_options=FAST_OPTIONS, small_cloud=small_cloud, small_splats=small_splats,
                           start_server=start_server, ControlledModel=ControlledModel, threaded_app=threaded_app)


# PostgreSQL, from Debian's ``postgresql`` package: initdb and pg_ctl run as an unprivileged user
# (PostgreSQL refuses root) on a free 127.0.0.1 port, once per test session; each test gets its own
# database. Without initdb on the machine the PostgreSQL cases skip, saying so.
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
