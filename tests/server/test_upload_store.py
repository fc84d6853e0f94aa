"""Upload stores: the directory store keeps a file where it was staged; a store whose references are not
paths (as an object store's keys are) carries a real upload through the server, and nothing of it is
left once the job is done or the upload refused."""

from __future__ import annotations

import shutil
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from graphwrit3r.clients.local_server import ThreadedServer
from graphwrit3r.server.app import create_app
from graphwrit3r.server.settings import ServerSettings
from graphwrit3r.server.upload_store import DirectoryUploadStore


def test_the_directory_store_keeps_files_where_they_were_staged(tmp_path):
    store = DirectoryUploadStore(tmp_path / "uploads")
    staged = store.staging_path("job-point_cloud.ply")
    assert staged.parent.is_dir()  # made on first use
    staged.write_bytes(b"ply\n")
    ref = store.keep(staged)
    assert ref == str(staged) and store.exists(ref)
    with store.local(ref) as path:
        assert path.read_bytes() == b"ply\n"
    store.delete(ref)
    store.delete(ref)  # another replica removed it already: not an error
    assert not store.exists(ref) and not staged.exists()


class KeyedStore:
    """Behaves like an object store: completed uploads move to its own place under a key, and a reader
    gets a temporary local copy."""

    def __init__(self, root: Path) -> None:
        self.staging, self.objects = root / "staging", root / "objects"
        self.staging.mkdir(parents=True)
        self.objects.mkdir()
        self.kept: list[str] = []
        self.deleted: list[str] = []
        self._lock = threading.Lock()

    def _object(self, ref: str) -> Path:
        assert ref.startswith("obj://"), ref
        return self.objects / ref.removeprefix("obj://")

    def staging_path(self, name: str) -> Path:
        return self.staging / name

    def keep(self, staged: Path) -> str:
        ref = f"obj://{staged.name}"
        shutil.move(staged, self._object(ref))
        with self._lock:
            self.kept.append(ref)
        return ref

    @contextmanager
    def local(self, ref: str) -> Iterator[Path]:
        with tempfile.TemporaryDirectory() as tmp:
            copy = Path(tmp) / self._object(ref).name
            shutil.copy(self._object(ref), copy)
            yield copy

    def exists(self, ref: str) -> bool:
        return self._object(ref).is_file()

    def delete(self, ref: str) -> None:
        self._object(ref).unlink(missing_ok=True)
        with self._lock:
            self.deleted.append(ref)


def test_a_store_with_its_own_references_serves_real_uploads(api, scans, tmp_path):
    store = KeyedStore(tmp_path / "store")
    app = create_app(ServerSettings(data_dir=tmp_path / "data"), model=api.ControlledModel(), upload_store=store)
    with ThreadedServer(app) as server, server.client() as client:
        accepted = api.upload(client, {"point_cloud": scans["ply_binary"][1]})
        assert accepted.status_code == 202, accepted.text
        job = api.wait_for_job(client, accepted.json()["job_id"])
        assert job["status"] == "succeeded", job
        assert len(client.get(f"/v1/scene-graphs/{job['graph_id']}").json()["objects"]) == 2
        [ref] = store.kept
        assert ref == f"obj://{job['id']}-point_cloud.ply" and set(store.deleted) == {ref}

        refused = api.upload(client, {"point_cloud": scans["ply_binary"][1]}, options='{"max_objects": "many"}')
        api.assert_error(refused, 422, "invalid_options")
        assert len(store.kept) == 2 and set(store.deleted) == set(store.kept)  # a refused upload is removed too
    assert list(store.objects.iterdir()) == [] and list(store.staging.iterdir()) == []
    uploads = tmp_path / "data" / "uploads"
    assert not uploads.exists() or list(uploads.iterdir()) == []  # the default directory was not used
