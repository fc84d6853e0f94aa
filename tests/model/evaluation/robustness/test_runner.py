"""The benchmark loop and report: exact numbers from known predictions, and the CLI end to end on a tiny model."""

import importlib.util
import json
import math
from pathlib import Path

import pytest

from graphwrit3r.model.evaluation.robustness.conditions import (
    Condition,
    ConditionUnavailable,
    condition_named,
)
from graphwrit3r.model.evaluation.robustness.runner import (
    F1_KEY,
    benchmark_rooms,
    format_rows,
    json_ready,
    report_rows,
    run_condition,
)
from graphwrit3r.model.evaluation.runner import EvalModality
from graphwrit3r.model.synth import SynthConfig
from graphwrit3r.model.synth.parts import Kind
from graphwrit3r.schemas import GenerateOptions

CONFIG = SynthConfig(min_points=4_000, max_points=6_000, min_splats=4_000, max_splats=6_000)
BENCH = Path(__file__).resolve().parents[4] / "bench" / "bench_robustness.py"


@pytest.fixture(scope="module")
def rooms():
    return benchmark_rooms(2, CONFIG)


def oracle(rooms, furniture_factor: float = 1.0):
    """A decoder that answers each clean room with its ground truth, furniture sizes times ``furniture_factor``."""
    answers = {}
    for _, scene in rooms:
        objects = [
            o.model_copy(update={"size": tuple(v * furniture_factor for v in o.size)})
            if scene.objects[o.id].kind is Kind.FURNITURE
            else o
            for o in scene.graph.objects
        ]
        answers[id(scene.point_cloud)] = scene.graph.model_copy(update={"objects": objects})

    def decode(point_cloud=None, gaussians=None, options=None):
        return answers[id(point_cloud)]

    return decode


def test_a_perfect_decoder_scores_one_and_measures_sizes(rooms, exact_config):
    clean = condition_named("clean")
    result = run_condition(clean, rooms, EvalModality.PCD, oracle(rooms), CONFIG, exact_config)
    summary = result.summary(exact_config)
    assert len(result.scores) == 2 and summary[F1_KEY] == 1.0
    assert result.size_ratio == pytest.approx(1.0) and len(result.size_ratios) > 0


def test_report_gives_drops_and_the_scale_furniture_came_back_at(rooms, exact_config):
    clean = condition_named("clean")
    # pretend the furniture was scaled by 1.25 and the model wrote each true size x0.8: a template writer
    scaled = Condition("furniture_x1.25", "test", clean.perturb, furniture_scale=1.25)
    missing = Condition("needs_more", "test", _unavailable)
    results = {
        "clean": run_condition(clean, rooms, EvalModality.PCD, oracle(rooms), CONFIG, exact_config),
        "furniture_x1.25": run_condition(scaled, rooms, EvalModality.PCD, oracle(rooms, 0.8), CONFIG, exact_config),
        "needs_more": run_condition(missing, rooms, EvalModality.PCD, oracle(rooms), CONFIG, exact_config),
    }
    rows = report_rows(results, [clean, scaled, missing], exact_config)
    assert rows[0]["f1_drop"] == 0.0
    assert rows[1]["size_ratio"] == pytest.approx(0.8, abs=1e-6)
    assert rows[1]["returned_scale"] == pytest.approx(1.0, abs=1e-6)  # 1.25 x 0.8: sizes came back unchanged
    assert rows[1]["f1_drop"] == 0.0  # 0.8 per axis still overlaps by IoU 0.51
    assert rows[2] == {"condition": "needs_more", "description": "test", "unavailable": "not here"}
    table = format_rows(rows)
    assert "needs_more       skipped: not here" in table and "1.000" in table


def _unavailable(scene, seed, config):
    raise ConditionUnavailable("not here")


def test_json_ready_turns_nan_into_null():
    assert json_ready({"a": [math.nan, 1.0], "b": math.inf}) == {"a": [None, 1.0], "b": None}


@pytest.mark.timeout(900)  # about 10 s of CPU; the wall-clock limit leaves room for a machine shared with other jobs
def test_bench_cli_runs_end_to_end_on_a_tiny_model(tiny_checkpoint, tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("bench_robustness", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = tmp_path / "robustness.json"
    argv = ["--model", str(tiny_checkpoint), "--rooms", "1", "--conditions", "y_down,no_such_field",
            "--max-new-tokens", "48", "--up-axis", "z", "--points", "5000", "--out", str(out)]
    assert bench.main(argv) == 2  # an unknown condition is refused before any work
    argv[argv.index("y_down,no_such_field")] = "y_down"
    assert bench.main(argv) == 0
    document = json.loads(out.read_text())
    rows = document["modalities"]["pcd"]
    assert [r["condition"] for r in rows] == ["clean", "y_down"]
    assert all(r["rooms"] == 1 and 0.0 <= r[F1_KEY] <= 1.0 for r in rows)
    assert document["options"]["up_axis"] == "z" and document["preset"] == "v3"
    assert "y_down" in capsys.readouterr().out


@pytest.mark.timeout(900)  # two settings of the previous test's run, one condition
def test_bench_cli_runs_each_box_fit_setting_on_the_same_rooms(tiny_checkpoint, tmp_path):
    spec = importlib.util.spec_from_file_location("bench_robustness", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = tmp_path / "robustness.json"
    argv = ["--model", str(tiny_checkpoint), "--rooms", "1", "--conditions", "clean", "--max-new-tokens", "48",
            "--up-axis", "z", "--points", "5000", "--box-fit", "off,measure", "--out", str(out)]
    assert bench.main(argv) == 2  # an unknown setting is refused before any work
    argv[argv.index("off,measure")] = "off,scan"
    assert bench.main(argv) == 0
    document = json.loads(out.read_text())
    assert sorted(document["modalities"]) == ["pcd box_fit=off", "pcd box_fit=scan"]
    options = document["options"]  # each setting's options where they differ from the defaults
    default = GenerateOptions().box_fit.value
    assert [options[f"box_fit={b}"].get("box_fit", default) for b in ("off", "scan")] == ["off", "scan"]
    assert all(r["rooms"] == 1 for rows in document["modalities"].values() for r in rows)
