"""Hostile inputs against a real server process: typed 4xx, no 5xx, no crash, bounded memory and time.

The server runs with a 4 MiB upload limit, so readers may inflate at most 64 MiB
(``server_read_limits``); each bomb below would inflate 256 MiB (plus a copy) under the old
fixed 4 GiB limit, so the RSS bounds fail loudly if the budgets regress. It serves the tiny
``endless`` checkpoint, which decodes until the options' limits, so cancels and the shutdown
drain meet a job that is really decoding. Peak RSS is the kernel's high-water mark (VmHWM, reset
through ``clear_refs`` before each case), not a sample.
"""

from __future__ import annotations

import contextlib
import signal
import socket
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import orjson
import pytest

from graphwrit3r.clients.local_server import LocalServer
from graphwrit3r.model.checkpoint.factory import make_random_checkpoint
from graphwrit3r.server.hostile_files import (
    multipart_head,
    ply_ascii_cloud,
    ply_ascii_wrong_width,
    ply_many_properties,
    spz_gzip_bomb,
    spz_v4_overclaim,
)
from graphwrit3r.server.model_protocol import server_read_limits

MIB = 1 << 20
UPLOAD_LIMIT = 4 * MIB
READ_SLOTS = 2
BODY_TIMEOUT_S = 2.0
INFLATE_LIMIT = server_read_limits(UPLOAD_LIMIT, 5_000_000).max_decompressed_bytes
SINGLE_BOUND = 2 * INFLATE_LIMIT  # peak RSS growth for one bomb: twice its largest working buffer
CONCURRENT_BOUND = READ_SLOTS * SINGLE_BOUND  # reads beyond the slots wait, so three bombs cost two
ASCII_POINTS = 90_000  # ~3.7 MB of text, under the upload limit
ASCII_DECODED = ASCII_POINTS * ((3 * 4 + 3) + (3 * 4 + 3 * 4))  # parsed rows + the xyz/rgb arrays returned
LONG = {"max_objects": 1000, "max_relationships": 10, "max_new_tokens": 65536, "seed": 0, "merge_iou": None}
STARTED: list[str] = []  # every job a test started, cancelled after it so the next finds the worker free
SHORT = {"max_objects": 2, "max_relationships": 2, "max_new_tokens": 16, "seed": 0}


@pytest.fixture(scope="module")
def hostile(tmp_path_factory: pytest.TempPathFactory):
    checkpoint = make_random_checkpoint(tmp_path_factory.mktemp("endless") / "tiny", endless=True)
    env = {"GRAPHWRIT3R_MAX_UPLOAD_BYTES": str(UPLOAD_LIMIT), "GRAPHWRIT3R_MAX_CONCURRENT_READS": str(READ_SLOTS),
           "GRAPHWRIT3R_MAX_QUEUE": "64", "GRAPHWRIT3R_BODY_TIMEOUT_S": str(BODY_TIMEOUT_S),
           "GRAPHWRIT3R_MAX_BATCH": "4", "GRAPHWRIT3R_SHUTDOWN_GRACE_S": "20"}
    proc = LocalServer(checkpoint, data_dir=tmp_path_factory.mktemp("hostile"), env=env).start()
    yield proc
    proc.stop()
    log = proc.log()
    assert "Traceback" not in log and "Segmentation" not in log, log[-3000:]
    lines = [line for line in log.splitlines() if line.strip()]
    records = [orjson.loads(line) for line in lines]  # every stderr line is one JSON object
    errors = [r for r in records if r["level"] in ("ERROR", "CRITICAL")]
    assert not errors, errors[:5]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("hostile-files")
    made = {"bomb.spz": spz_gzip_bomb(256 * MIB), "overclaim_v4.spz": spz_v4_overclaim(5_000_000),
            "many_properties.ply": ply_many_properties(30_000), "huge_header.ply": ply_many_properties(60_000),
            "wrong_width.ply": ply_ascii_wrong_width(5000), "ascii.ply": ply_ascii_cloud(ASCII_POINTS)}
    for name, data in made.items():
        (folder / name).write_bytes(data)
    return {name: folder / name for name in made}


def _status_kib(pid: int, key: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    raise AssertionError(f"no {key}")


class PeakRss:
    """Growth of the server's peak RSS (VmHWM) over a block, from its RSS when the block starts."""

    def __init__(self, server: LocalServer) -> None:
        self.pid = server.process.pid

    def __enter__(self) -> PeakRss:
        Path(f"/proc/{self.pid}/clear_refs").write_text("5")  # VmHWM := VmRSS now
        self.start = _status_kib(self.pid, "VmRSS")
        return self

    def __exit__(self, *exc: object) -> None:
        self.growth = _status_kib(self.pid, "VmHWM") - self.start


def _post(server: LocalServer, field: str, path: Path, options: dict | None = None, **params):
    files = {field: (path.name, path.read_bytes(), "application/octet-stream")}
    if options is not None:
        files["options"] = (None, orjson.dumps(options).decode(), "application/json")
    with server.client() as c:
        response = c.post("/v1/scene-graphs", files=files, params=params or None)
    if response.status_code == 202:
        STARTED.append(response.json()["job_id"])
    return response


@pytest.fixture(autouse=True)
def _cancel_leftover_jobs(hostile):
    yield
    if hostile.process.poll() is None:
        with hostile.client() as c:
            for job_id in STARTED:
                c.delete(f"/v1/jobs/{job_id}")
    STARTED.clear()


def _healthy(server: LocalServer) -> None:
    assert server.process.poll() is None, server.log()[-3000:]
    with server.client() as c:
        assert c.get("/healthz").status_code == 200
        assert c.get("/readyz").status_code == 200


def _expect(response, status: int, code: str) -> None:
    assert response.status_code == status, response.text
    assert response.json()["error"]["code"] == code, response.text


def _wait_status(server: LocalServer, job_id: str, wanted: set[str], timeout: float = 120.0) -> float:
    """Seconds until the job reaches one of ``wanted`` (one keep-alive connection, a poll every 20 ms)."""
    started = time.monotonic()
    with server.client() as c:
        while time.monotonic() - started < timeout:
            if c.get(f"/v1/jobs/{job_id}").json()["status"] in wanted:
                return time.monotonic() - started
            time.sleep(0.02)
    raise AssertionError(f"job {job_id} never reached {wanted}")


def _cancel(server: LocalServer, job_id: str) -> tuple[float, float]:
    """(seconds the DELETE took, seconds from its answer until the job is cancelled)."""
    started = time.monotonic()
    with server.client() as c:
        assert c.delete(f"/v1/jobs/{job_id}").status_code in (200, 202)
    asked = time.monotonic() - started
    return asked, _wait_status(server, job_id, {"cancelled"}, 30.0)


@pytest.mark.parametrize(("name", "code"), [("bomb.spz", "decompression_bomb"),
                                            ("overclaim_v4.spz", "decompression_bomb"),
                                            ("many_properties.ply", "too_many_properties"),
                                            ("huge_header.ply", "ply_header_too_large"),
                                            ("wrong_width.ply", "count_mismatch")])
def test_each_hostile_file_is_a_typed_422_within_the_memory_bound(hostile, files, name, code):
    field = "point_cloud" if name.endswith(".ply") else "gaussians"
    with PeakRss(hostile) as rss:
        started = time.monotonic()
        response = _post(hostile, field, files[name])
        elapsed = time.monotonic() - started
    _expect(response, 422, code)
    assert rss.growth <= SINGLE_BOUND, f"{name}: RSS grew {rss.growth / MIB:.0f} MiB (bound {SINGLE_BOUND / MIB:.0f})"
    assert elapsed < 20, f"{name} took {elapsed:.1f} s"
    print(f"{name}: {response.status_code} {code}, +{rss.growth / MIB:.1f} MiB RSS, {elapsed:.2f} s")
    _healthy(hostile)


def test_an_ascii_ply_costs_at_most_twice_its_working_size(hostile, files):
    """Working size: the upload (streamed through in 1 MiB pieces) plus what it decodes to. The old
    reader held ~25x the file's size in Python objects (3.7 MB -> ~90 MB); the bound also covers the
    job's encode, which starts at once."""
    working = files["ascii.ply"].stat().st_size + ASCII_DECODED
    with PeakRss(hostile) as rss:
        response = _post(hostile, "point_cloud", files["ascii.ply"], SHORT)
    assert response.status_code == 202, response.text
    assert rss.growth <= 2 * working, f"ASCII: +{rss.growth / MIB:.1f} MiB (bound {2 * working / MIB:.1f})"
    print(f"ascii.ply ({files['ascii.ply'].stat().st_size / MIB:.1f} MiB): +{rss.growth / MIB:.1f} MiB RSS "
          f"(bound {2 * working / MIB:.1f})")
    _wait_status(hostile, response.json()["job_id"], {"succeeded", "failed", "cancelled"})
    _healthy(hostile)


def test_three_concurrent_bombs_stay_within_the_read_budget(hostile, files):
    with PeakRss(hostile) as rss, ThreadPoolExecutor(3) as pool:
        answers = list(pool.map(lambda _: _post(hostile, "gaussians", files["bomb.spz"]), range(3)))
    for response in answers:
        assert response.status_code in (422, 503), response.text
        assert response.json()["error"]["code"] in ("decompression_bomb", "busy_reading")
    assert rss.growth <= CONCURRENT_BOUND, f"3 bombs: RSS grew {rss.growth / MIB:.0f} MiB"
    print(f"3 concurrent bombs: +{rss.growth / MIB:.1f} MiB RSS (bound {CONCURRENT_BOUND / MIB:.0f})")
    _healthy(hostile)


def test_allowed_option_maxima_never_crash_the_server(hostile, scans):
    """max_relationships=10000 used to overflow llguidance's stack and kill the process (and its restart)."""
    options = {"max_objects": 1000, "max_relationships": 10000, "max_new_tokens": 64, "seed": 0}
    response = _post(hostile, "point_cloud", scans["ply_binary"][1], options, wait="true")
    assert response.status_code == 200, response.text
    _healthy(hostile)


def test_options_and_cursors_past_their_limits_are_422(hostile, scans):
    given = [{"id": k, "label": "chair", "center": [0, 0, 0], "size": [1, 1, 1]} for k in range(1001)]
    _expect(_post(hostile, "point_cloud", scans["ply_binary"][1], {"objects": given}), 422, "invalid_options")
    with hostile.client() as c:
        _expect(c.get("/v1/scene-graphs", params={"cursor": str(2**63)}), 422, "invalid_cursor")
        assert c.get("/v1/scene-graphs", params={"cursor": str(2**63 - 1)}).status_code == 200
    _healthy(hostile)


def _raw_upload_head(server: LocalServer, declared: int) -> tuple[socket.socket, str]:
    boundary = "hostileboundary"
    host, port = server.url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=30)
    sock.sendall(f"POST /v1/scene-graphs HTTP/1.1\r\nHost: {host}\r\nContent-Length: {declared}\r\n"
                 f"Content-Type: multipart/form-data; boundary={boundary}\r\n\r\n".encode())
    sock.sendall(multipart_head(boundary, "point_cloud", "room.ply") + b"ply\nformat ascii 1.0\n" + b"0" * 200_000)
    return sock, boundary


def _leftover_uploads(server: LocalServer) -> list[Path]:
    return [p for p in (server.serve_dir / "uploads").iterdir() if p.is_file()]


def _metric(server: LocalServer, needle: str) -> float:
    with server.client() as c:
        text = c.get("/metrics").text
    return sum(float(line.rsplit(" ", 1)[1]) for line in text.splitlines() if needle in line and line[0] != "#")


def test_a_client_that_disconnects_mid_upload_is_a_499_at_info(hostile):
    before = _metric(hostile, 'status="499"')
    sock, _ = _raw_upload_head(hostile, 3 * MIB)
    sock.close()
    deadline = time.monotonic() + 30
    while _metric(hostile, 'status="499"') <= before:
        assert time.monotonic() < deadline, "the disconnect was never counted as 499"
        time.sleep(0.05)
    records = [orjson.loads(line) for line in hostile.log().splitlines() if line.strip()]
    aborts = [r for r in records if r["message"] == "client disconnected during the upload"]
    assert aborts and aborts[-1]["level"] == "INFO"
    assert any(r["message"] == "request" and r.get("status") == 499 for r in records)
    assert not _leftover_uploads(hostile)
    _healthy(hostile)


def test_a_stalled_upload_is_cut_after_the_body_timeout(hostile):
    sock, _ = _raw_upload_head(hostile, 3 * MIB)
    started = time.monotonic()
    answer = b""
    while chunk := sock.recv(65536):  # the server answers, then closes the connection
        answer += chunk
    elapsed = time.monotonic() - started
    sock.close()
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 408"), answer[:300]
    assert orjson.loads(body)["error"]["code"] == "body_timeout"
    assert BODY_TIMEOUT_S - 0.5 <= elapsed < BODY_TIMEOUT_S + 15, elapsed  # its clock starts at the last chunk
    assert not _leftover_uploads(hostile)
    print(f"stalled upload: 408 body_timeout after {elapsed:.1f} s, connection closed")
    _healthy(hostile)


def test_an_oversized_request_head_gets_a_json_400(hostile):
    host, port = hostile.url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=30) as sock:
        # h11 refuses a head that is still incomplete past the limit (as a long one arriving in pieces is)
        sock.sendall(f"GET /healthz HTTP/1.1\r\nHost: {host}\r\nX-Big: {'a' * 40_000}".encode())
        time.sleep(0.5)
        with contextlib.suppress(OSError):  # already answered and closed
            sock.sendall(b"\r\n\r\n")
        answer = b""
        while chunk := sock.recv(65536):
            answer += chunk
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 400") and b"application/json" in head, answer[:300]
    assert orjson.loads(body)["error"]["code"] == "bad_request"
    _healthy(hostile)


def test_cancel_inside_a_running_batch_takes_under_two_seconds(hostile, scans):
    cloud = scans["ply_binary"][1]
    first = _post(hostile, "point_cloud", cloud, LONG).json()["job_id"]
    _wait_status(hostile, first, {"running"})
    batch = [_post(hostile, "point_cloud", cloud, LONG).json()["job_id"] for _ in range(2)]  # queued behind it
    batches_before = _metric(hostile, "graphwrit3r_batch_size_count")
    _cancel(hostile, first)
    for job_id in batch:
        _wait_status(hostile, job_id, {"running"})
    time.sleep(1.0)  # well inside the batched decode (it runs until 65536 tokens)
    with hostile.client() as c:
        assert c.get(f"/v1/jobs/{batch[0]}").json()["status"] == "running"
    asked, stopped = _cancel(hostile, batch[0])
    assert asked + stopped <= 2.0, f"cancel inside a batch took {asked:.2f} s to ask + {stopped:.2f} s to stop"
    print(f"cancel inside a batch of 2: {asked + stopped:.2f} s (DELETE {asked:.2f} s, then {stopped:.2f} s)")
    _cancel(hostile, batch[1])
    assert _metric(hostile, "graphwrit3r_batch_size_count") >= batches_before
    _healthy(hostile)


def test_sigterm_drains_with_503_shutting_down_and_keeps_reads_working(hostile, scans):
    """Last in the module: it stops the server. A job is decoding, so the server drains for it."""
    cloud = scans["ply_binary"][1]
    running = _post(hostile, "point_cloud", cloud, LONG).json()["job_id"]
    _wait_status(hostile, running, {"running"})
    hostile.process.send_signal(signal.SIGTERM)
    time.sleep(0.5)
    _expect(_post(hostile, "point_cloud", cloud, SHORT), 503, "shutting_down")
    with hostile.client() as c:
        assert c.get(f"/v1/jobs/{running}").status_code == 200  # reads still answer during the drain
        assert c.get("/readyz").status_code == 503
        assert c.delete(f"/v1/jobs/{running}").status_code in (200, 202)  # its end lets the drain finish
    assert hostile.process.wait(30) in (0, -signal.SIGTERM)
