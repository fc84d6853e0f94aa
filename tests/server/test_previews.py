"""Scan previews: kept with each inferred graph, served in every upload format, gone with the graph."""

from __future__ import annotations

from pathlib import Path

import httpx
import numpy as np
import pytest

from graphwrit3r.clients import GraphWriterClient
from graphwrit3r.clients.local_server import LocalServer, shared_test_server
from graphwrit3r.model.io import read_scan, write_gaussians_ply, write_point_cloud_ply, write_spz
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.schemas import GenerateOptions
from graphwrit3r.server.previews import MAX_PREVIEW_POINTS, MEDIA_TYPE, decode_preview, encode_preview

OPTIONS = GenerateOptions(max_objects=2, max_relationships=0, max_new_tokens=60, seed=0)


def _cloud(n: int, seed: int = 0) -> PointCloud:
    rng = np.random.default_rng(seed)
    return PointCloud(xyz=(rng.random((n, 3)) * [4, 3, 2.5]).astype(np.float32), rgb=rng.random((n, 3)).astype(np.float32))


def _splats(n: int) -> GaussianSplat:
    cloud = _cloud(n, seed=1)
    return GaussianSplat(xyz=cloud.xyz, rgb=cloud.rgb, opacity=np.full(n, 0.9, np.float32),
                         scale=np.full((n, 3), 0.02, np.float32), quat=np.tile(np.float32([1, 0, 0, 0]), (n, 1)))


def test_encode_decimates_to_a_few_hundred_kilobytes() -> None:
    cloud = _cloud(200_000)
    data = encode_preview(cloud)
    xyz, rgb = decode_preview(data)
    assert len(xyz) == MAX_PREVIEW_POINTS and len(data) <= 400_000
    assert encode_preview(cloud) == data  # the same subset every time
    rows = {tuple(p) for p in cloud.xyz.tolist()}
    assert all(tuple(p) in rows for p in xyz[:200].tolist())  # real points, not resampled ones
    assert rgb.dtype == np.uint8 and rgb.max() > 200
    small = _cloud(10)
    np.testing.assert_array_equal(decode_preview(encode_preview(small))[0], small.xyz)
    with pytest.raises(ValueError):
        decode_preview(data[:-1])


@pytest.fixture(scope="module")
def server() -> LocalServer:
    return shared_test_server()


def _infer(server: LocalServer, path: Path, field: str) -> str:
    with GraphWriterClient(server.url) as client:
        if field == "gaussians":
            return client.generate(gaussians=path, options=OPTIONS).id
        return client.generate(path, options=OPTIONS).id


@pytest.mark.parametrize("kind", ["ply", "3dgs.ply", "spz"])
def test_every_upload_format_gets_a_preview_of_its_points(server: LocalServer, tmp_path: Path, kind: str) -> None:
    path = tmp_path / f"scan.{kind}"
    if kind == "ply":
        write_point_cloud_ply(path, _cloud(3000))
    elif kind == "3dgs.ply":
        write_gaussians_ply(path, _splats(3000))
    else:
        write_spz(path, _splats(3000), version=3)
    graph_id = _infer(server, path, "point_cloud" if kind == "ply" else "gaussians")
    answer = httpx.get(f"{server.url}/v1/scene-graphs/{graph_id}/preview", timeout=30)
    assert answer.status_code == 200 and answer.headers["content-type"] == MEDIA_TYPE
    xyz, _ = decode_preview(answer.content)
    scan = read_scan(path)
    assert len(xyz) == len(scan.xyz) == 3000
    np.testing.assert_allclose(xyz.min(0), scan.xyz.min(0), atol=1e-3)
    np.testing.assert_allclose(xyz.max(0), scan.xyz.max(0), atol=1e-3)


def test_preview_lives_as_long_as_its_graph(server: LocalServer, tmp_path: Path) -> None:
    path = tmp_path / "room.ply"
    write_point_cloud_ply(path, _cloud(500))
    graph_id = _infer(server, path, "point_cloud")
    stored = server.serve_dir / "previews" / f"{graph_id}.gw3p"
    assert stored.exists()
    assert httpx.delete(f"{server.url}/v1/scene-graphs/{graph_id}", timeout=30).status_code == 204
    answer = httpx.get(f"{server.url}/v1/scene-graphs/{graph_id}/preview", timeout=30)
    assert answer.status_code == 404 and answer.json()["error"]["code"] == "preview_not_found"
    assert not stored.exists()


def test_an_imported_graph_has_no_preview(server: LocalServer) -> None:
    with GraphWriterClient(server.url) as client:
        graph_id = client.import_graph({"objects": [], "relationships": []}).id
    answer = httpx.get(f"{server.url}/v1/scene-graphs/{graph_id}/preview", timeout=30)
    assert answer.status_code == 404 and answer.json()["error"]["code"] == "preview_not_found"
