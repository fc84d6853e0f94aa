"""Scans larger than one room over HTTP: partitioned into a rooms layer, and a clear 422 past the limits."""

from __future__ import annotations

import json

import numpy as np

from graphwrit3r.model.io import PointCloud, write_point_cloud_ply


def _two_rooms(path, scale: float = 1.0):
    """Two 5 m x 4 m rooms with a door between them (floor, walls, lintel above the door)."""
    rng = np.random.default_rng(0)
    parts = []
    for x0 in (0.0, 5.0):
        n = 3000
        parts.append(np.c_[rng.uniform(x0, x0 + 5, n), rng.uniform(0, 4, n), np.zeros(n)])
        for ax, ay, bx, by in ((x0, 0, x0 + 5, 0), (x0 + 5, 0, x0 + 5, 4), (x0 + 5, 4, x0, 4), (x0, 4, x0, 0)):
            s, m = rng.random(2500), 2500
            parts.append(np.c_[ax + s * (bx - ax), ay + s * (by - ay), rng.random(m) * 2.6])
    xyz = np.concatenate(parts)
    door = (np.abs(xyz[:, 0] - 5) < 0.1) & (xyz[:, 1] > 1.5) & (xyz[:, 1] < 2.4) & (xyz[:, 2] > 0.02) & (xyz[:, 2] < 2.1)
    xyz = (xyz[~door] * np.array([scale, scale, 1.0])).astype(np.float32)
    write_point_cloud_ply(path, PointCloud(xyz=xyz, rgb=np.full_like(xyz, 0.5)))
    return path


def test_partitioned_upload_returns_a_rooms_layer(server, api, tmp_path):
    scan = _two_rooms(tmp_path / "flat.ply")
    options = json.dumps({"max_objects": 2, "max_relationships": 2, "max_new_tokens": 96, "seed": 0, "partition": "rooms"})
    with server.client() as client:
        response = api.upload(client, {"point_cloud": scan}, options=options, wait=True)
        assert response.status_code == 200, response.text
        graph = response.json()
        assert [r["label"] for r in graph["rooms"]] == ["room", "room"]
        assert all(len(r["polygon"]) >= 3 for r in graph["rooms"])
        job = client.get(response.headers["Location"]).json()
    assert job["progress"]["rooms"] == 2 and job["progress"]["rooms_done"] == 2


def test_floor_larger_than_the_limit_is_422_at_upload(server, api, tmp_path):
    scan = _two_rooms(tmp_path / "huge.ply", scale=11.0)  # 110 m x 44 m: over the default 2500 m2
    with server.client() as client:
        error = api.assert_error(api.upload(client, {"point_cloud": scan}), 422, "floor_too_large")
        assert error["details"]["max_area_m2"] == 2500 and error["details"]["area_m2"] > 4000
        ok = api.upload(client, {"point_cloud": scan}, options=json.dumps({"partition": "off", "max_new_tokens": 16}))
        assert ok.status_code == 202, ok.text  # the limit binds partitioned scans only
