import json

import numpy as np

from graphwrit3r.cli import main
from graphwrit3r.model.io import read_scan
from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.schemas.graph import SceneGraph


def test_synth_cli_writes_the_dataset_layout(tmp_path):
    assert main(["synth", "--split", "test", "--count", "2", "--start", "5", "--out", str(tmp_path), "--quiet"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(f"synth-test-00000{i}{ext}" for i in (5, 6) for ext in (".ply", ".3dgs.ply", ".graph.json"))
    scene = generate_scene(scene_seed("test", 5))
    cloud = read_scan(tmp_path / "synth-test-000005.ply")
    splats = read_scan(tmp_path / "synth-test-000005.3dgs.ply")
    assert isinstance(cloud, PointCloud) and isinstance(splats, GaussianSplat)
    assert len(cloud) == len(scene.point_cloud) and len(splats) == len(scene.gaussians)
    assert np.allclose(cloud.xyz, scene.point_cloud.xyz)
    assert np.allclose(cloud.rgb, scene.point_cloud.rgb, atol=1 / 255)
    assert np.allclose(splats.xyz, scene.gaussians.xyz)
    assert np.allclose(splats.opacity, scene.gaussians.opacity, atol=1e-4)
    assert np.allclose(splats.scale, scene.gaussians.scale, rtol=1e-4)
    graph = SceneGraph.model_validate(json.loads((tmp_path / "synth-test-000005.graph.json").read_text()))
    assert graph == scene.graph


def test_synth_cli_rejects_bad_counts(tmp_path, capsys):
    assert main(["synth", "--split", "val", "--count", "0", "--out", str(tmp_path)]) == 2
    assert "--count" in capsys.readouterr().err
    assert main(["synth", "--split", "val", "--count", "1", "--start", "-3", "--out", str(tmp_path)]) == 2


def test_synth_cli_writes_v3_scenes_with_their_version(tmp_path):
    assert main(["synth", "--split", "test", "--count", "1", "--preset", "v3", "--out", str(tmp_path), "--quiet"]) == 0
    graph = SceneGraph.model_validate(json.loads((tmp_path / "synth-test-000000.graph.json").read_text()))
    assert graph.model.version == "3"
    assert graph == generate_scene(scene_seed("test", 0), SynthConfig.preset("v3")).graph


def test_synth_cli_writes_apartments_with_their_rooms(tmp_path, capsys):
    from graphwrit3r.model.synth.apartment import generate_apartment

    assert main(["synth", "--split", "test", "--count", "1", "--layout", "apartment", "--rooms", "2",
                 "--out", str(tmp_path)]) == 0
    assert "rooms (" in capsys.readouterr().out
    graph = SceneGraph.model_validate(json.loads((tmp_path / "apartment-test-000000.graph.json").read_text()))
    assert graph == generate_apartment(scene_seed("test", 0), 2, SynthConfig.preset("v3")).graph
    assert len(graph.rooms) >= 2 and (tmp_path / "apartment-test-000000.ply").exists()
    assert main(["synth", "--split", "test", "--count", "1", "--layout", "apartment", "--rooms", "9",
                 "--out", str(tmp_path)]) == 2
    assert "--rooms" in capsys.readouterr().err
