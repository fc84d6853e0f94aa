"""Two real server processes sharing one database (a SQLite file, or PostgreSQL) and one data directory
(uploads): a job submitted on one is streamed from the other, and a stream cut by the death of its
process resumes with ``Last-Event-ID`` on the survivor with no event lost or repeated."""

from __future__ import annotations

import signal

import httpx
import orjson
import pytest

from graphwrit3r.clients.local_server import LocalServer

pytestmark = pytest.mark.timeout(900)  # two server processes start at once: minutes on a loaded machine

OPTIONS = '{"max_objects": 3, "max_relationships": 3, "max_new_tokens": 200, "seed": 0}'


def _events(lines) -> list[tuple[int, str, dict]]:
    """Parse SSE lines as they arrive; stop early by breaking out of the caller's loop."""
    block: dict[str, str] = {}
    for line in lines:
        if line == "":
            if "event" in block:
                yield int(block["id"]), block["event"], orjson.loads(block["data"])
            block = {}
        elif not line.startswith(":") and ": " in line:
            key, value = line.split(": ", 1)
            block[key] = value


def _stream(client: httpx.Client, url: str, after: int | None = None, stop_after: int | None = None) -> list:
    headers = {"Last-Event-ID": str(after)} if after is not None else {}
    seen = []
    with client.stream("GET", url, headers=headers, timeout=120) as response:
        assert response.status_code == 200, response.read()
        for event in _events(response.iter_lines()):
            seen.append(event)
            if stop_after is not None and len(seen) >= stop_after:
                break
    return seen


@pytest.fixture(params=["sqlite", "postgres"])
def replicas(request, checkpoint, tmp_path):
    """Both servers start at once (a SQLite server takes back every running job when it starts)."""
    shared = tmp_path / "shared"  # with SQLite, the database file lies in it too
    env = {"GRAPHWRIT3R_LEASE_S": "1", "GRAPHWRIT3R_EVENT_POLL_S": "0.05", "GRAPHWRIT3R_QUEUE_POLL_S": "0.2",
           "GRAPHWRIT3R_SHUTDOWN_GRACE_S": "5"}
    if request.param == "postgres":
        env["GRAPHWRIT3R_DATABASE_URL"] = request.getfixturevalue("postgres_url")
    servers = [LocalServer(checkpoint, data_dir=tmp_path / name, extra_args=("--data-dir", str(shared)), env=env)
               for name in ("a", "b")]
    for server in servers:  # both start up at once
        server.start(wait_ready=False)
    try:
        yield [server.wait_ready() for server in servers]
    finally:
        for server in servers:
            server.stop()


def test_any_replica_streams_any_job_and_a_cut_stream_resumes_on_the_other(replicas, scans, api):
    a, b = replicas
    with a.client() as on_a, b.client() as on_b:
        accepted = api.upload(on_a, {"point_cloud": scans["ply_binary"][1]}, options=OPTIONS)
        assert accepted.status_code == 202, accepted.text
        job_id, events_url = accepted.json()["job_id"], accepted.json()["events_url"]
        whole = _stream(on_b, events_url)  # submitted on A, followed on B to the end
        assert whole[-1][1] == "graph" and [seq for seq, _, _ in whole] == list(range(len(whole)))
        graph = on_b.get(f"/v1/scene-graphs/{whole[-1][2]['graph']['id']}").json()
        assert whole[-1][2]["graph"] == graph
        assert [d["object"]["id"] for _, kind, d in whole if kind == "object"] == [o["id"] for o in graph["objects"]]

        second = api.upload(on_b, {"point_cloud": scans["spz"][1]}, options=OPTIONS)
        assert second.status_code == 202, second.text
        url = second.json()["events_url"]
        head = _stream(on_b, url, stop_after=2)  # B's stream ...
    b.stop(signal.SIGKILL)  # ... is cut: B dies, with the job perhaps running on it
    with a.client() as on_a:
        rest = _stream(on_a, url, after=head[-1][0])  # resumed on A after the last event B sent
        stored = _stream(on_a, url)
        job = api.wait_for_job(on_a, second.json()["job_id"], timeout=120)
        assert on_a.get(f"/v1/jobs/{job_id}").json()["status"] == "succeeded"
    assert head + rest == stored, "an event was lost or sent twice across the resume"
    assert [seq for seq, _, _ in stored] == list(range(len(stored)))
    assert stored[-1][1] == "graph" and job["status"] == "succeeded"
    assert stored[-1][2]["graph"]["id"] == job["graph_id"]
    assert sum(kind == "graph" for _, kind, _ in stored) == 1
