"""The GLB export passes the Khronos glTF validator (npm ``gltf-validator``) when a checkout has it.

Install once with ``npm install --prefix DIR gltf-validator`` and point ``GLTF_VALIDATOR_DIR`` at
``DIR``; without it (or without ``node``) the test is skipped.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from graphwrit3r.schemas import Relationship, SceneGraph, SceneObject
from graphwrit3r.schemas.export import to_glb

SCRIPT = """
const v = require('gltf-validator');
const data = new Uint8Array(require('fs').readFileSync(process.argv[1]));
v.validateBytes(data).then(r => console.log(JSON.stringify(r.issues)));
"""


def test_glb_is_clean_in_the_khronos_validator(tmp_path: Path) -> None:
    modules = Path(os.environ.get("GLTF_VALIDATOR_DIR", "/nonexistent")) / "node_modules"
    node = shutil.which("node")
    if node is None or not (modules / "gltf-validator").is_dir():
        pytest.skip("set GLTF_VALIDATOR_DIR to a folder with node_modules/gltf-validator")
    graph = SceneGraph(
        objects=[SceneObject(id=1, label="floor", center=(2, 2, 0), size=(4, 4, 0.05), yaw=0.0),
                 SceneObject(id=2, label="wall", center=(4, 2, 1.2), size=(0.1, 4, 2.4), yaw=0.0),
                 SceneObject(id=3, label="chair", center=(1, 1, 0.45), size=(0.5, 0.5, 0.9), yaw=0.6, confidence=0.7)],
        relationships=[Relationship(subject=3, predicate="standing on", object=1, confidence=0.9)],
    )
    path = tmp_path / "room.glb"
    path.write_bytes(to_glb(graph))
    out = subprocess.run([node, "-e", SCRIPT, str(path)], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "NODE_PATH": str(modules)}, check=True)
    issues = json.loads(out.stdout)
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, issues["messages"][:10]
