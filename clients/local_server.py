"""Start a real ``graphwrit3r serve`` on a free loopback port, for tests, benchmarks and notebooks.

The one launcher: :class:`LocalServer` runs the server as its own process (the server, client and
viewer tests talk to it exactly as a user's code would talk to a deployed server, so they exercise
the real wire format end to end); :class:`ThreadedServer` runs an app already built in this process
under a real uvicorn in a thread, for tests of special settings that must start fast.
"""

from __future__ import annotations

import atexit
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx

from .errors import GraphWriterError

SERVER_FAILED = "server_failed"
LOG_TAIL_CHARS = 4000


READY_WALL_S = 900.0  # the longest wall-clock wait for a server that gets almost no CPU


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
    The server keeps its data in ``serve_dir`` (``data_dir/data``); ``env`` adds ``GRAPHWRIT3R_*`` settings.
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
        env: dict[str, str] | None = None,
    ) -> None:
        self.model_dir = Path(model_dir) if model_dir is not None else None
        self._tmp = None if data_dir else tempfile.TemporaryDirectory(prefix="graphwrit3r-server-")
        self.data_dir = Path(data_dir) if data_dir else Path(self._tmp.name)
        self.serve_dir = self.data_dir / "data"
        self.port = port or free_port()
        self.extra_args = extra_args
        self.ready_timeout_s = ready_timeout_s
        self.threads = threads
        self.env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads), **(env or {})}
        self.log_path = self.data_dir / "server.log"
        self._process: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def process(self) -> subprocess.Popen[bytes] | None:
        return self._process

    def command(self) -> list[str]:
        serve_args = [
            "--host", "127.0.0.1", "--port", str(self.port), "--data-dir", str(self.serve_dir), *self.extra_args,
        ]
        if self.model_dir is None:
            return [sys.executable, "-c", _RANDOM_MODEL_SCRIPT, str(self.data_dir / "random-ckpt"), *serve_args]
        return [sys.executable, "-m", "graphwrit3r", "serve", "--model", str(self.model_dir), *serve_args]

    def start(self, wait_ready: bool = True) -> LocalServer:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        with open(self.log_path, "ab") as log:
            self._process = subprocess.Popen(self.command(), stdout=log, stderr=subprocess.STDOUT, env=self.env)
        if wait_ready:
            self._wait_ready()
        return self

    def wait_ready(self) -> LocalServer:
        """After ``start(wait_ready=False)``: lets several servers start up at once, then waits for each."""
        self._wait_ready()
        return self

    def client(self, **kwargs: Any) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=60.0, **kwargs)

    def _wait_ready(self) -> None:
        """Wait for /readyz, charging the server's own CPU time (``ready_timeout_s``) rather than the wall clock.

        Start-up is CPU-bound (importing torch and transformers, building the model: ~10 CPU s). On a
        shared machine the process may get a few percent of a core, so a wall-clock limit fails healthy
        servers; a CPU budget fails only one that is really stuck working, and ``READY_WALL_S`` one that
        makes no progress at all.
        """
        started = time.monotonic()
        while True:
            if self._process is not None and self._process.poll() is not None:
                raise GraphWriterError(SERVER_FAILED, f"server exited with {self._process.returncode}: {self.log_tail()}")
            try:
                answer = httpx.get(f"{self.url}/readyz", timeout=5.0)
                if answer.status_code == 200 and answer.json().get("ready"):
                    return
            except (httpx.HTTPError, ValueError):
                pass
            waited = time.monotonic() - started
            used = cpu_seconds(self._process.pid) if self._process is not None else None
            if (used if used is not None else waited) > self.ready_timeout_s or waited > READY_WALL_S:
                break
            time.sleep(0.1)
        self.stop(signal.SIGKILL)
        raise GraphWriterError(SERVER_FAILED, f"server not ready after {waited:.0f} s ({used} CPU s): {self.log_tail()}")

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def log_tail(self) -> str:
        return self.log()[-LOG_TAIL_CHARS:]

    def _halt(self, sig: int, timeout: float) -> int | None:
        """Send ``sig`` and wait (then kill); the exit code, None when nothing ran."""
        process, self._process = self._process, None
        if process is None:
            return None
        if process.poll() is None:
            process.send_signal(sig)
            try:
                process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)
        return process.returncode

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 20.0) -> int | None:
        """Stop the server (and remove a data directory made for it); its exit code."""
        code = self._halt(sig, timeout)
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        return code

    def restart(self, sig: int = signal.SIGTERM) -> int | None:
        """Stop with ``sig`` (SIGKILL simulates a crash) and start again on the same port and data.

        Returns the old process's exit code; the new one is ready when this returns.
        """
        code = self._halt(sig, 20.0)
        self.start()
        return code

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


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a process (Linux ``/proc``; None elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class ThreadedServer:
    """A real uvicorn server for an in-process app, on a free 127.0.0.1 port, in a background thread.

    Starts in well under a second (no new interpreter), so tests of special settings stay fast.
    """

    def __init__(self, app: Any, ready_path: str | None = "/readyz", timeout: float = 30.0,
                 **uvicorn_options: Any) -> None:
        import uvicorn

        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        # h11 and asyncio as `graphwrit3r serve` runs, not whatever "auto" finds (the ray extra brings
        # httptools and uvloop)
        options = {"http": "h11", "loop": "asyncio", **uvicorn_options}
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_config=None, access_log=False,
                                lifespan="on", timeout_graceful_shutdown=2, **options)
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._server.run, name=f"uvicorn-{self.port}", daemon=True)
        self._ready_path = ready_path
        self._timeout = timeout

    def __enter__(self) -> ThreadedServer:
        self._thread.start()
        deadline = time.monotonic() + self._timeout
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("threaded uvicorn did not start")
            time.sleep(0.01)
        while self._ready_path is not None:
            if httpx.get(self.url + self._ready_path, timeout=2).status_code == 200:
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"{self._ready_path} never answered 200")
            time.sleep(0.02)
        return self

    def client(self, **kwargs: Any) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=30.0, **kwargs)

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(30)

    def __exit__(self, *exc: object) -> None:
        self.stop()
