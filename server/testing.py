"""Start a real ``graphwrit3r serve`` process on loopback, for tests of the server and of its clients.

Test support only (like ``graphwrit3r.model.checkpoint.factory``): nothing in the product imports it.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

READY_TIMEOUT_S = 90.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass
class ServerProcess:
    """A running ``graphwrit3r serve``; ``client`` talks to it over loopback."""

    process: subprocess.Popen
    url: str
    data_dir: Path
    log_path: Path
    command: list[str]
    env: dict[str, str]

    def client(self, **kwargs) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=60.0, **kwargs)

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 30.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
        return self.process.returncode

    def restart(self, sig: int = signal.SIGTERM) -> int:
        """Stop with ``sig`` (SIGKILL simulates a crash), start again on the same port and data dir.

        Returns the old process's exit code; the new one is ready when this returns.
        """
        code = self.stop(sig)
        with open(self.log_path, "ab") as log_file:
            self.process = subprocess.Popen(self.command, stdout=log_file, stderr=subprocess.STDOUT, env=self.env)
        wait_until_ready(self)
        return code


def start_server(checkpoint: Path, data_dir: Path, env: dict[str, str] | None = None,
                 wait_ready: bool = True) -> ServerProcess:
    """Run ``graphwrit3r serve`` on a free 127.0.0.1 port; ``env`` adds ``GRAPHWRIT3R_*`` settings."""
    port = free_port()
    data_dir.mkdir(parents=True, exist_ok=True)
    log_path = data_dir / f"server-{port}.log"
    full_env = {**os.environ, "OMP_NUM_THREADS": "1", "GRAPHWRIT3R_SHUTDOWN_GRACE_S": "5", **(env or {})}
    command = [sys.executable, "-m", "graphwrit3r", "serve", "--model", str(checkpoint), "--host", "127.0.0.1",
               "--port", str(port), "--data-dir", str(data_dir)]
    with open(log_path, "wb") as log_file:
        process = subprocess.Popen(command, stdout=log_file, stderr=subprocess.STDOUT, env=full_env)
    server = ServerProcess(process, f"http://127.0.0.1:{port}", data_dir, log_path, command, full_env)
    if wait_ready:
        wait_until_ready(server)
    return server


def wait_until_ready(server: ServerProcess) -> None:
    deadline = time.monotonic() + READY_TIMEOUT_S
    while time.monotonic() < deadline:
        if server.process.poll() is not None:
            raise RuntimeError(f"server exited with {server.process.returncode}:\n{server.log()[-4000:]}")
        try:
            if httpx.get(f"{server.url}/readyz", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    server.stop(signal.SIGKILL)
    raise RuntimeError(f"server not ready in {READY_TIMEOUT_S} s:\n{server.log()[-4000:]}")


class ThreadedServer:
    """A real uvicorn server for an in-process app, on a free 127.0.0.1 port, in a background thread.

    Starts in well under a second (no new interpreter), so tests of special settings stay fast.
    """

    def __init__(self, app, ready_path: str | None = "/readyz", timeout: float = 30.0) -> None:
        import threading

        import uvicorn

        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_config=None, access_log=False,
                                lifespan="on", timeout_graceful_shutdown=2)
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

    def client(self, **kwargs) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=30.0, **kwargs)

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(30)

    def __exit__(self, *exc: object) -> None:
        self.stop()
