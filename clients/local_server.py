"""Start a real ``graphwrit3r serve`` process on a free loopback port, for tests and notebooks.

The client tests (and the viewer's browser test) talk to this process exactly as a user's code
would talk to a deployed server, so they exercise the real wire format end to end.
"""

from __future__ import annotations

import atexit
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from .errors import GraphWriterError

SERVER_FAILED = "server_failed"
LOG_TAIL_CHARS = 4000


def free_port() -> int:
    """A loopback port that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


# Makes a tiny random checkpoint and serves it from ONE process, so torch is imported once, not twice.
_RANDOM_MODEL_SCRIPT = (
    "import sys\n"
    "from graphwrit3r.model.checkpoint.factory import make_random_checkpoint\n"
    "from graphwrit3r.cli import main\n"
    "make_random_checkpoint(sys.argv[1])\n"
    "sys.exit(main(['serve', '--model', sys.argv[1], *sys.argv[2:]]))\n"
)


class LocalServer:
    """``with LocalServer(model_dir) as server: GraphWriterClient(server.url)...``

    ``model_dir=None`` serves a tiny random-weight checkpoint made at start (tests only: it decodes noise).
    """

    def __init__(
        self,
        model_dir: str | Path | None,
        *,
        data_dir: str | Path | None = None,
        port: int | None = None,
        extra_args: tuple[str, ...] = (),
        ready_timeout_s: float = 240.0,
        threads: int = 1,
    ) -> None:
        self.model_dir = Path(model_dir) if model_dir is not None else None
        self._tmp = None if data_dir else tempfile.TemporaryDirectory(prefix="graphwrit3r-server-")
        self.data_dir = Path(data_dir) if data_dir else Path(self._tmp.name)
        self.port = port or free_port()
        self.extra_args = extra_args
        self.ready_timeout_s = ready_timeout_s
        self.threads = threads
        self.log_path = self.data_dir / "server.log"
        self._process: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> LocalServer:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        serve_args = [
            "--host", "127.0.0.1", "--port", str(self.port), "--data-dir", str(self.data_dir / "data"), *self.extra_args,
        ]
        if self.model_dir is None:
            command = [sys.executable, "-c", _RANDOM_MODEL_SCRIPT, str(self.data_dir / "random-ckpt"), *serve_args]
        else:
            command = [sys.executable, "-m", "graphwrit3r", "serve", "--model", str(self.model_dir), *serve_args]
        env = {**os.environ, "OMP_NUM_THREADS": str(self.threads), "MKL_NUM_THREADS": str(self.threads)}
        with open(self.log_path, "wb") as log:
            self._process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)
        self._wait_ready()
        return self

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + self.ready_timeout_s
        while time.monotonic() < deadline:
            if self._process is not None and self._process.poll() is not None:
                raise GraphWriterError(SERVER_FAILED, f"server exited with {self._process.returncode}: {self.log_tail()}")
            try:
                answer = httpx.get(f"{self.url}/readyz", timeout=2.0)
                if answer.status_code == 200 and answer.json().get("ready"):
                    return
            except (httpx.HTTPError, ValueError):
                pass
            time.sleep(0.25)
        self.stop()
        raise GraphWriterError(SERVER_FAILED, f"server not ready after {self.ready_timeout_s:g} s: {self.log_tail()}")

    def log_tail(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")[-LOG_TAIL_CHARS:]
        except OSError:
            return ""

    def stop(self) -> None:
        process, self._process = self._process, None
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> LocalServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


_shared: dict[str, LocalServer] = {}


def shared_server(model_dir: str | Path | None, key: str = "default", extra_args: tuple[str, ...] = ()) -> LocalServer:
    """One server per process and ``key``, stopped at exit: test suites in several folders share it."""
    server = _shared.get(key)
    if server is None or server._process is None or server._process.poll() is not None:
        server = LocalServer(model_dir, extra_args=extra_args).start()
        _shared[key] = server
        atexit.register(server.stop)
    return server


def shared_test_server() -> LocalServer:
    """A server on a tiny random-weight checkpoint, made once per process (tests only: it decodes noise)."""
    server = _shared.get("test")
    if server is not None and server._process is not None and server._process.poll() is None:
        return server
    return shared_server(None, key="test", extra_args=("--cors-origin", "*"))


def write_demo_scan(path: str | Path, points: int = 4000, seed: int = 0) -> Path:
    """A small binary PLY room (floor, a table-sized box, a chair-sized box) for smoke tests.

    Written with numpy alone so a test needs neither the model package nor a PLY library.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    n_floor = points // 2
    floor = np.c_[rng.uniform(0, 4, n_floor), rng.uniform(0, 3, n_floor), rng.normal(0, 0.005, n_floor)]
    table = rng.uniform([1.0, 1.0, 0.0], [2.2, 1.8, 0.75], (points // 4, 3))
    chair = rng.uniform([2.6, 1.1, 0.0], [3.1, 1.6, 0.9], (points - n_floor - points // 4, 3))
    xyz = np.concatenate([floor, table, chair]).astype("<f4")
    rgb = np.concatenate([
        np.tile([150, 150, 150], (len(floor), 1)), np.tile([160, 110, 60], (len(table), 1)),
        np.tile([60, 90, 200], (len(chair), 1)),
    ]).astype("u1")
    rows = np.empty(len(xyz), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    for i, axis in enumerate("xyz"):
        rows[axis] = xyz[:, i]
    for i, channel in enumerate(("red", "green", "blue")):
        rows[channel] = rgb[:, i]
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(rows)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    path = Path(path)
    path.write_bytes(header.encode("ascii") + rows.tobytes())
    return path
