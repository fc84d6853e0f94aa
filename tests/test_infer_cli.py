"""``graphwrit3r infer`` through its entry point, in-process, on files the tests write."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from graphwrit3r.cli_output import EXIT_BAD_INPUT
from graphwrit3r.model.io import write_point_cloud_ply, write_splat_file
from graphwrit3r.schemas import SceneGraph

from .model.conftest import random_room, splats_from


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

    return make_random_checkpoint(tmp_path_factory.mktemp("tiny") / "ckpt", seed=0)


def _infer(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "graphwrit3r", "infer", *args], capture_output=True, text=True, timeout=300)


def test_infer_point_cloud_and_splat_only(tiny_checkpoint, tmp_path):
    cloud = random_room(0, n=400)
    write_point_cloud_ply(tmp_path / "room.ply", cloud)
    write_splat_file(tmp_path / "room.splat", splats_from(cloud))
    options = json.dumps({"max_objects": 2, "max_new_tokens": 120})
    out = tmp_path / "room.graph.json"
    done = _infer(str(tmp_path / "room.ply"), "--model", str(tiny_checkpoint), "--options", options, "-o", str(out))
    assert done.returncode == 0, done.stderr
    graph = SceneGraph.model_validate_json(out.read_text())
    assert [i.modality for i in graph.inputs] == ["point_cloud"] and graph.inputs[0].format == "ply_point_cloud"
    done = _infer(str(tmp_path / "room.splat"), "--model", str(tiny_checkpoint), "--options", options)
    assert done.returncode == 0, done.stderr
    assert [i.modality for i in SceneGraph.model_validate_json(done.stdout).inputs] == ["gaussians"]


def test_infer_reports_bad_input_as_json(tiny_checkpoint, tmp_path):
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nend_header\n")
    done = _infer(str(tmp_path / "bad.ply"), "--model", str(tiny_checkpoint))
    assert done.returncode == EXIT_BAD_INPUT and not done.stdout
    assert "code" in json.loads(done.stderr.strip().splitlines()[-1])["error"]
    done = _infer(str(tmp_path / "bad.ply"), "--options", "{not json")
    assert done.returncode == EXIT_BAD_INPUT and json.loads(done.stderr.strip().splitlines()[-1])["error"]["code"] == "invalid_options"
