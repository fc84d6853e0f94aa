"""A restart keeps stored graphs and queued jobs; work a dead process left running is re-queued or failed.

Uses the shared server: jobs are written into its database behind its back (what a process killed
mid-work leaves there), then it is killed with SIGKILL and started again on the same data dir.
"""

from __future__ import annotations

import shutil
import signal
from datetime import UTC, datetime, timedelta

import orjson

from graphwrit3r.schemas.api import JobStatus
from graphwrit3r.schemas.graph import SceneGraph, SceneObject
from graphwrit3r.schemas.options import GenerateOptions
from graphwrit3r.server.storage import JobRecord, SQLiteStorage, UploadedFile

OPTIONS = {"max_objects": 2, "max_relationships": 2, "max_new_tokens": 96, "seed": 0}


def _left_behind(data_dir, scan, job_id: str, status: JobStatus, attempts: int, minutes_ago: int) -> JobRecord:
    path = data_dir / "uploads" / f"{job_id}-point_cloud.ply"
    shutil.copy(scan, path)
    return JobRecord(id=job_id, status=status, attempts=attempts, options=GenerateOptions(**OPTIONS),
                     files=[UploadedFile("point_cloud", str(path), "room.ply", path.stat().st_size)],
                     created_at=datetime.now(UTC) - timedelta(minutes=minutes_ago))


def test_crash_and_restart_keep_graphs_and_jobs(server, scans, api):
    scan = scans["ply_binary"][1]
    storage = SQLiteStorage(server.serve_dir / "graphwrit3r.sqlite3")  # WAL: a second writer is fine
    storage.put_job(_left_behind(server.serve_dir, scan, "queued1", JobStatus.QUEUED, 0, 3))
    storage.put_job(_left_behind(server.serve_dir, scan, "running1", JobStatus.RUNNING, 1, 2))
    storage.put_job(_left_behind(server.serve_dir, scan, "exhausted", JobStatus.RUNNING, 2, 1))
    storage.close()
    old = SceneGraph(objects=[SceneObject(id=0, label="sofa", center=(1, 1, 0.4), size=(2, 1, 0.8), yaw=0)])
    with server.client() as client:
        imported = client.post("/v1/scene-graphs/import", json=old.model_dump(mode="json")).json()["id"]
        submitted = [api.upload(client, {"point_cloud": scan}, options=orjson.dumps(OPTIONS).decode())
                     .json()["job_id"] for _ in range(3)]

    assert server.restart(signal.SIGKILL) == -signal.SIGKILL  # a crash, not a clean stop

    with server.client() as client:
        assert client.get(f"/v1/scene-graphs/{imported}").json()["objects"][0]["label"] == "sofa"
        for job_id in ["queued1", "running1", *submitted]:  # none lost: each finishes after the restart
            job = api.wait_for_job(client, job_id)
            assert job["status"] == "succeeded", job
            assert client.get(f"/v1/scene-graphs/{job['graph_id']}").status_code == 200
        assert client.get("/v1/jobs/running1").json()["attempts"] == 2
        exhausted = client.get("/v1/jobs/exhausted").json()
        assert exhausted["status"] == "failed" and exhausted["error"]["code"] == "interrupted"
        assert not (server.serve_dir / "uploads" / "queued1-point_cloud.ply").exists(), "upload kept"
        # a finished job's event stream, after its live log is gone, is a summary ending in the graph
        kinds = [line.split(": ", 1)[1] for line in client.get("/v1/jobs/queued1/events").text.splitlines()
                 if line.startswith("event: ")]
        assert kinds[-1] == "graph"
