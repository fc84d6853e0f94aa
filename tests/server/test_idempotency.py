"""``Idempotency-Key`` on uploads: a retried request gets the job the first one created, across a
restart of the server, on SQLite and on PostgreSQL; the same key with another request is refused."""

from __future__ import annotations

import pytest

from graphwrit3r.clients.local_server import ThreadedServer
from graphwrit3r.schemas.api import JobStatus
from graphwrit3r.server.app import create_app
from graphwrit3r.server.settings import ServerSettings
from graphwrit3r.server.storage import open_storage


@pytest.fixture(params=["sqlite", "postgres"])
def database_url(request):
    return request.getfixturevalue("postgres_url") if request.param == "postgres" else None


def _serve(api, tmp_path, database_url):
    settings = ServerSettings(data_dir=tmp_path, database_url=database_url)
    return ThreadedServer(create_app(settings, model=api.ControlledModel()))


def test_same_key_same_request_is_one_job_across_a_restart(api, scans, tmp_path, database_url):
    scan = {"point_cloud": scans["ply_binary"][1]}
    key = {"Idempotency-Key": "upload-7f3a"}
    with _serve(api, tmp_path, database_url) as srv, srv.client() as c:
        first = api.upload(c, scan, headers=key)
        assert first.status_code == 202 and "Idempotent-Replayed" not in first.headers
        job_id = first.json()["job_id"]
        again = api.upload(c, scan, headers=key)
        assert again.status_code == 202 and again.json()["job_id"] == job_id
        assert again.headers["Idempotent-Replayed"] == "true" and again.headers["Location"] == f"/v1/jobs/{job_id}"
        other_options = api.upload(c, scan, options='{"max_objects": 1}', headers=key)
        assert api.assert_error(other_options, 422, "idempotency_key_reused")["details"]["job_id"] == job_id
        other_file = api.upload(c, {"point_cloud": scans["ply_ascii"][1]}, headers=key)
        api.assert_error(other_file, 422, "idempotency_key_reused")
        api.assert_error(api.upload(c, scan, headers={"Idempotency-Key": "bad key"}), 422, "invalid_idempotency_key")
        fresh = api.upload(c, scan, headers={"Idempotency-Key": "upload-other"})
        assert fresh.status_code == 202 and fresh.json()["job_id"] != job_id
        assert api.wait_for_job(c, job_id)["status"] == "succeeded"
    with _serve(api, tmp_path, database_url) as srv, srv.client() as c:  # a new process on the same data
        replay = api.upload(c, scan, headers=key, wait=True)
        assert replay.status_code in (200, 202) and replay.headers["Idempotent-Replayed"] == "true"
        assert replay.headers["Location"] == f"/v1/jobs/{job_id}"
        assert c.get(f"/v1/jobs/{job_id}").json()["status"] == "succeeded"
        api.assert_error(api.upload(c, scan, options='{"seed": 3}', headers=key), 422, "idempotency_key_reused")
    storage = open_storage(database_url, tmp_path / "graphwrit3r.sqlite3")
    try:
        assert storage.count_jobs(list(JobStatus)) == 2  # the keyed job and "upload-other"; no duplicates
    finally:
        storage.close()
    assert not any((tmp_path / "uploads").iterdir()), "a replayed request left its upload behind"
