"""Hostile inputs against a real server process: typed 4xx, no 5xx, no crash, bounded memory and time.

The server runs with a 4 MiB upload limit, so readers may inflate at most 64 MiB
(``server_read_limits``); each bomb below would inflate 256 MiB (plus a copy) under the old
fixed 4 GiB limit, so the RSS bounds fail loudly if the budgets regress.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import orjson
import pytest

from graphwrit3r.clients.local_server import LocalServer
from graphwrit3r.server.hostile_files import (
    ply_many_properties,
    spz_gzip_bomb,
    spz_v4_overclaim,
)
from graphwrit3r.server.model_protocol import server_read_limits

MIB = 1 << 20
UPLOAD_LIMIT = 4 * MIB
READ_SLOTS = 2
INFLATE_LIMIT = server_read_limits(UPLOAD_LIMIT, 5_000_000).max_decompressed_bytes
SINGLE_BOUND = 2 * INFLATE_LIMIT  # peak RSS growth for one upload: twice its largest working buffer
CONCURRENT_BOUND = READ_SLOTS * SINGLE_BOUND  # reads beyond the slots wait, so three bombs cost two


@pytest.fixture(scope="module")
def hostile(checkpoint: Path, tmp_path_factory: pytest.TempPathFactory):
    env = {"GRAPHWRIT3R_MAX_UPLOAD_BYTES": str(UPLOAD_LIMIT), "GRAPHWRIT3R_MAX_CONCURRENT_READS": str(READ_SLOTS),
           "GRAPHWRIT3R_MAX_QUEUE": "64"}
    proc = LocalServer(checkpoint, data_dir=tmp_path_factory.mktemp("hostile"),
                       env={"GRAPHWRIT3R_SHUTDOWN_GRACE_S": "5", **env}).start()
    yield proc
    proc.stop()
    log = proc.log()
    assert "Traceback" not in log and "Segmentation" not in log, log[-3000:]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("hostile-files")
    made = {"bomb.spz": spz_gzip_bomb(256 * MIB), "overclaim_v4.spz": spz_v4_overclaim(5_000_000),
            "many_properties.ply": ply_many_properties(30_000)}
    for name, data in made.items():
        (folder / name).write_bytes(data)
    return {name: folder / name for name in made}


def _rss(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS")


class PeakRss:
    """Samples the server's VmRSS every 5 ms; ``growth`` is the peak above the RSS at the start."""

    def __init__(self, server: LocalServer) -> None:
        self.pid = server.process.pid
        self.start = self.peak = _rss(self.pid)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def _sample(self) -> None:
        while not self._stop.wait(0.005):
            self.peak = max(self.peak, _rss(self.pid))

    def __enter__(self) -> PeakRss:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    @property
    def growth(self) -> int:
        return self.peak - self.start


def _post(server: LocalServer, field: str, path: Path, options: str | None = None):
    files = {field: (path.name, path.read_bytes(), "application/octet-stream")}
    if options is not None:
        files["options"] = (None, options, "application/json")
    with server.client() as c:
        return c.post("/v1/scene-graphs", files=files)


def _healthy(server: LocalServer) -> None:
    assert server.process.poll() is None, server.log()[-3000:]
    with server.client() as c:
        assert c.get("/healthz").status_code == 200


def _expect(response, status: int, code: str) -> None:
    assert response.status_code == status, response.text
    assert response.json()["error"]["code"] == code, response.text


@pytest.mark.parametrize(("name", "code"), [("bomb.spz", "decompression_bomb"),
                                            ("overclaim_v4.spz", "decompression_bomb"),
                                            ("many_properties.ply", "too_many_properties")])
def test_each_hostile_file_is_a_typed_422_within_the_memory_bound(hostile, files, name, code):
    field = "point_cloud" if name.endswith(".ply") else "gaussians"
    with PeakRss(hostile) as rss:
        started = time.monotonic()
        response = _post(hostile, field, files[name])
        elapsed = time.monotonic() - started
    _expect(response, 422, code)
    assert rss.growth <= SINGLE_BOUND, f"{name}: RSS grew {rss.growth / MIB:.0f} MiB (bound {SINGLE_BOUND / MIB:.0f})"
    assert elapsed < 10, f"{name} took {elapsed:.1f} s"
    print(f"{name}: {response.status_code} {code}, +{rss.growth / MIB:.0f} MiB RSS, {elapsed:.2f} s")
    _healthy(hostile)


def test_three_concurrent_bombs_stay_within_the_read_budget(hostile, files):
    with PeakRss(hostile) as rss, ThreadPoolExecutor(3) as pool:
        answers = list(pool.map(lambda _: _post(hostile, "gaussians", files["bomb.spz"]), range(3)))
    for response in answers:
        assert response.status_code in (422, 503), response.text
        assert response.json()["error"]["code"] in ("decompression_bomb", "busy_reading")
    assert rss.growth <= CONCURRENT_BOUND, f"3 bombs: RSS grew {rss.growth / MIB:.0f} MiB"
    print(f"3 concurrent bombs: +{rss.growth / MIB:.0f} MiB RSS (bound {CONCURRENT_BOUND / MIB:.0f})")
    _healthy(hostile)


def test_allowed_option_maxima_never_crash_the_server(hostile, scans):
    """max_relationships=10000 used to overflow llguidance's stack and kill the process (and its restart)."""
    options = orjson.dumps({"max_objects": 1000, "max_relationships": 10000, "max_new_tokens": 64, "seed": 0}).decode()
    with hostile.client() as c:
        response = c.post("/v1/scene-graphs", params={"wait": "true"},
                          files={"point_cloud": ("a.ply", scans["ply_binary"][1].read_bytes()),
                                 "options": (None, options, "application/json")})
    assert response.status_code == 200, response.text
    _healthy(hostile)


def test_options_and_cursors_past_their_limits_are_422(hostile, scans):
    given = [{"id": k, "label": "chair", "center": [0, 0, 0], "size": [1, 1, 1]} for k in range(1001)]
    response = _post(hostile, "point_cloud", scans["ply_binary"][1], orjson.dumps({"objects": given}).decode())
    _expect(response, 422, "invalid_options")
    with hostile.client() as c:
        _expect(c.get("/v1/scene-graphs", params={"cursor": str(2**63)}), 422, "invalid_cursor")
        assert c.get("/v1/scene-graphs", params={"cursor": str(2**63 - 1)}).status_code == 200
    _healthy(hostile)
