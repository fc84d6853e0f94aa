"""The evidence re-scoring of a stored eval run, on one generated room with a true and an invented box."""

from __future__ import annotations

import json

from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed
from graphwrit3r.model.synth.cli import write_scene
from graphwrit3r.schemas.graph import SceneObject


def test_eval_evidence_scores_the_stored_predictions_again_on_the_scan(tmp_path, load_bench, capsys):
    module = load_bench("eval_evidence")
    config = SynthConfig(points_per_m2=150, min_points=8000, max_points=20000, make_gaussians=False)
    scene = generate_scene(scene_seed("test", 2), config)
    data, run = tmp_path / "data", tmp_path / "run"
    data.mkdir()
    files = write_scene(scene, data)
    name = files["graph"].name.removesuffix(".graph.json")
    wall = next(o for o in scene.graph.objects if o.label == "wall")
    invented = SceneObject(id=99, label="sofa", center=(wall.center[0], wall.center[1], 6.0), size=(2.0, 1.0, 0.8), yaw=0.0)
    pred = scene.graph.model_copy(update={"objects": [replace_evidence(wall, 0.5), replace_evidence(invented, 0.5)], "relationships": []})
    (run / "pcd").mkdir(parents=True)
    (run / "pcd" / f"{name}.pred.json").write_text(pred.model_dump_json(), encoding="utf-8")
    scores = {"scene_id": name, "num_gt_objects": len(scene.graph.objects), "pred_hits": [True, False], "pred_evidence": [0.5, 0.5]}
    (run / "pcd" / f"{name}.scores.json").write_text(json.dumps(scores), encoding="utf-8")

    rows, n_gt, evidence = module.measured(run, data, "pcd")
    assert [r["label"] for r in rows] == ["wall", "sofa"] and n_gt == len(scene.graph.objects)
    assert evidence[0] > 0.9 and evidence[1] == 0.0  # measured again, not the stored 0.5
    text = module.report(rows, n_gt, evidence, (0.4,))
    assert f"no filter          kept    2  P  50.0  R {100 / n_gt:5.1f}" in text
    assert "min_evidence 0.4   kept    1  P 100.0" in text
    assert "wall 1/0/0/0" in text and "sofa 0/0/0/1" in text
    module.main(["--run", str(run), "--data", str(data), "--modality", "pcd", "3dgs"])
    printed = capsys.readouterr().out
    assert "min_evidence 0.4   kept    1  P 100.0" in printed
    assert f"3dgs: no stored predictions under {run / '3dgs'}" in printed


def replace_evidence(obj: SceneObject, evidence: float) -> SceneObject:
    return obj.model_copy(update={"evidence": evidence})

