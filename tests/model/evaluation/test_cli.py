import json

import numpy as np
import pytest

from graphwrit3r.cli import main
from graphwrit3r.cli_output import EXIT_BAD_INPUT
from graphwrit3r.model.evaluation.loaders import discover_scenes
from graphwrit3r.model.evaluation.runner import EvalModality, evaluate
from graphwrit3r.schemas.options import GenerateOptions, RelationPass


def dataset(tmp_path, build, with_scans=False):
    data = tmp_path / "data"
    data.mkdir()
    gt = build.graph(build.four(), [(0, "close by", 1), (1, "standing on", 2)])
    for name in ("room_a", "room_b"):
        (data / f"{name}.graph.json").write_text(gt.model_dump_json())
        if with_scans:
            from graphwrit3r.model.io import PointCloud, write_point_cloud_ply

            rng = np.random.default_rng(0)
            xyz = rng.uniform(0, 4, size=(3000, 3)).astype(np.float32)
            write_point_cloud_ply(data / f"{name}.ply", PointCloud(xyz=xyz, rgb=rng.random((3000, 3), dtype=np.float32)))
    return data, gt


def test_eval_cli_scores_stored_predictions_and_writes_json(tmp_path, build, capsys):
    data, gt = dataset(tmp_path, build)
    preds = tmp_path / "preds"
    preds.mkdir()
    (preds / "room_a.json").write_text(gt.model_dump_json())  # perfect
    half = build.graph(build.four()[:2], [(0, "close by", 1)])
    (preds / "room_b.json").write_text(half.model_dump_json())
    out = tmp_path / "out"
    rc = main(["eval", "--data", str(data), "--predictions", str(preds), "--out", str(out), "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert printed.splitlines()[3].startswith("pcd")
    summary = json.loads((out / "summary.json").read_text())
    numbers = summary["modalities"]["pcd"]["summary"]
    assert numbers["obj_r@5"] == pytest.approx(6 / 8)  # 4 + 2 of 8 objects
    assert numbers["pred_r@3"] == pytest.approx(3 / 4)
    assert numbers["f1@0.25"] == pytest.approx((1 + 4 / 6) / 2)
    assert summary["config"]["multi_predicate"] == "each"
    scene = json.loads((out / "pcd" / "room_b.scores.json").read_text())
    assert scene["num_matched"] == 2 and scene["object_ranks"][2] is None
    assert (out / "pcd" / "room_a.pred.json").is_file() and (out / "table.txt").read_text().strip()
    beds = summary["modalities"]["pcd"]["per_class"]["bed"]  # room_b's prediction has no bed
    assert (beds["gt"], beds["pred"], beds["recall@0.25"]) == (2, 1, 0.5)
    assert "bed" in (out / "per_class.txt").read_text()
    # An earlier run's output directory (NAME.pred.json under pcd/) can be scored again as is.
    again = tmp_path / "again"
    assert main(["eval", "--data", str(data), "--predictions", str(out), "--out", str(again), "--no-progress"]) == 0
    assert json.loads((again / "summary.json").read_text())["modalities"] == summary["modalities"]


def test_merge_iou_merges_repeats_in_stored_predictions(tmp_path, build, capsys):
    data, gt = dataset(tmp_path, build)
    preds = tmp_path / "preds"
    preds.mkdir()
    first = gt.objects[0]
    repeat = first.model_copy(update={"id": 99, "center": (first.center[0] + 0.05, *first.center[1:])})
    doubled = gt.model_copy(update={"objects": [*gt.objects, repeat]})
    for name in ("room_a", "room_b"):
        (preds / f"{name}.json").write_text(doubled.model_dump_json())

    def pred_counts(*flags: str) -> list[int]:
        out = tmp_path / ("out" + "".join(flags).replace(".", "_"))
        assert main(["eval", "--data", str(data), "--predictions", str(preds), "--out", str(out), "--no-progress", *flags]) == 0
        return [json.loads((out / "pcd" / f"{n}.scores.json").read_text())["num_pred_objects"] for n in ("room_a", "room_b")]

    n = len(gt.objects)
    assert pred_counts() == [n + 1, n + 1]  # stored graphs are scored as they are
    assert pred_counts("--merge-iou", "0.25") == [n, n]
    assert pred_counts("--merge-iou", "none") == [n + 1, n + 1]
    assert main(["eval", "--data", str(data), "--predictions", str(preds), "--merge-iou", "lots"]) == EXIT_BAD_INPUT
    assert "bad decoding option" in capsys.readouterr().err


def test_eval_cli_reports_bad_dataset_with_a_code(tmp_path, capsys):
    assert main(["eval", "--data", str(tmp_path / "nope"), "--predictions", str(tmp_path)]) == EXIT_BAD_INPUT
    assert json.loads(capsys.readouterr().err.splitlines()[-1])["error"]["code"] == "dataset_not_found"


def test_missing_scans_are_skipped_and_gt_objects_are_passed(tmp_path, build):
    data, gt = dataset(tmp_path, build)
    seen = []

    def predictor(scene, modality, options):
        seen.append(options)
        return gt

    evaluate(discover_scenes(data), predictor, [EvalModality.PCD], gt_objects=True, progress=False)
    assert [len(o.objects) for o in seen] == [4, 4] and seen[0].objects[2].label == "bed"
    from graphwrit3r.model.evaluation.runner import ModelPredictor

    skipped = evaluate(discover_scenes(data), ModelPredictor(writer=None), [EvalModality.GAUSSIANS], progress=False)
    assert dict(skipped["3dgs"].skipped) == {"missing_gaussians": 2} and not skipped["3dgs"].scores


def test_eval_cli_runs_a_random_checkpoint_end_to_end(tmp_path, build):
    from graphwrit3r.model.checkpoint.factory import make_random_checkpoint

    data, _ = dataset(tmp_path, build, with_scans=True)
    ckpt = make_random_checkpoint(tmp_path / "ckpt")
    out = tmp_path / "out"
    argv = ["eval", "--data", str(data), "--model", str(ckpt), "--limit", "1", "--out", str(out), "--no-progress"]
    assert main([*argv, "--max-new-tokens", "64", "--gt-objects"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["gt_objects"] is True and summary["modalities"]["pcd"]["scenes_scored"] == 1
    pred = json.loads((out / "pcd" / "room_a.pred.json").read_text())
    assert isinstance(pred["objects"], list)


def test_unreadable_scan_is_recorded_and_the_run_goes_on(tmp_path, build):
    from graphwrit3r.model.evaluation.runner import ModelPredictor

    data, gt = dataset(tmp_path, build)
    (data / "room_a.ply").write_bytes(b"ply\nformat nonsense\n")

    class Writer:
        def generate(self, point_cloud=None, gaussians=None, options=None):
            return gt

    scenes = discover_scenes(data)
    results = evaluate(scenes, ModelPredictor(Writer()), [EvalModality.PCD], progress=False)
    pcd = results["pcd"]
    assert list(pcd.errors) == ["room_a"] and pcd.errors["room_a"]["code"]
    assert dict(pcd.skipped) == {"missing_point_cloud": 1} and not pcd.scores


def test_eval_cli_reports_a_missing_model_with_a_code(tmp_path, build, capsys):
    data, _ = dataset(tmp_path, build)
    assert main(["eval", "--data", str(data), "--model", str(tmp_path / "no-model"), "--no-progress"]) == EXIT_BAD_INPUT
    assert json.loads(capsys.readouterr().err.splitlines()[-1])["error"]["code"] == "model_not_found"


def test_no_align_decodes_scans_as_stored():
    import argparse

    from graphwrit3r.model.evaluation.cli import _base_options, add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    plain = _base_options(parser.parse_args(["--data", "d"]))
    # no flags: the model's defaults, aligned, except that every object is kept and scored (the filter is applied when scoring)
    assert plain == GenerateOptions(min_evidence=None)
    assert _base_options(parser.parse_args(["--data", "d", "--grounding", "off"])) == GenerateOptions(grounding="off")
    options = _base_options(parser.parse_args(["--data", "d", "--no-align", "--max-objects", "5"]))
    assert options.align_walls is False and options.max_objects == 5
    assert options.relation_pass is RelationPass.SEPARATE, "the default: relationships in their own pass"
    joint = _base_options(parser.parse_args(["--data", "d", "--relation-pass", "joint"]))
    assert joint.relation_pass is RelationPass.JOINT and joint.align_walls is True
    assert _base_options(parser.parse_args(["--data", "d", "--box-fit", "scan"])) == GenerateOptions(min_evidence=None, box_fit="scan")
