import pytest

from graphwrit3r.model.evaluation import SceneScores, ScoreConfig, score_scene
from graphwrit3r.model.evaluation.per_class import format_per_class_table, summarize_per_class


def rows_of(scores: list[SceneScores], config: ScoreConfig):
    return summarize_per_class([s.per_class for s in scores], config.iou_thresholds)


def test_per_class_counts_missing_extra_and_misplaced_objects(build):
    config = ScoreConfig(embedder=build.embedder())
    gt = build.graph(build.four(("chair", "chair", "table", "bed")), [])  # at x = 0, 3, 6, 9
    pred = build.graph(
        [
            build.obj(0, "chair", 0.0),  # exact
            build.obj(1, "chair", 3.4),  # 0.4 m off
            build.obj(2, "chair", 20.0),  # nothing there
            build.obj(3, "table", 6.0),  # exact
        ],
        [],
    )
    rows = rows_of([score_scene(pred, gt, config)], config)
    assert list(rows) == ["chair", "table", "bed"]  # most ground truth first, then by predictions, then name
    chair = rows["chair"]
    assert (chair["gt"], chair["pred"]) == (2, 3)
    # The 0.4 m shift leaves 0.2/0.6 of the width: IoU = 0.2 / (2 * 0.6 - 0.2) = 0.2 < 0.25.
    assert chair["recall@0.25"] == pytest.approx(1 / 2) and chair["precision@0.25"] == pytest.approx(1 / 3)
    assert chair["median_center_distance"] == pytest.approx(0.2)  # median of 0.0 and 0.4
    assert rows["table"]["recall@0.5"] == 1.0 and rows["table"]["median_center_distance"] == 0.0
    bed = rows["bed"]
    assert (bed["gt"], bed["pred"], bed["recall@0.25"], bed["precision@0.25"]) == (1, 0, 0.0, None)
    assert bed["median_center_distance"] is None  # never predicted: infinitely far


def test_per_class_true_positives_add_up_to_the_class_aware_detection_count(build):
    config = ScoreConfig(embedder=build.embedder())
    gt = build.graph(build.four(("chair", "table", "chair", "lamp")), [])
    pred = build.graph(build.four(("chair", "chair", "chair", "lamp")), [])
    scores = score_scene(pred, gt, config)
    for t in config.iou_thresholds:
        assert sum(c.true_positives[t] for c in scores.per_class.values()) == scores.true_positives[t] == 3


def test_per_class_rows_pool_over_scenes_and_survive_json(build):
    config = ScoreConfig(embedder=build.embedder())
    gt = build.graph(build.four(), [])  # chair, table, bed, lamp
    found_all = score_scene(gt, gt, config)
    found_half = score_scene(build.graph(build.four()[:2], []), gt, config)
    again = SceneScores.from_dict(found_half.to_dict(config))
    assert again.per_class == found_half.per_class
    rows = rows_of([found_all, again], config)
    assert rows["chair"]["recall@0.25"] == 1.0 and rows["chair"]["gt"] == 2
    assert rows["bed"]["recall@0.25"] == 0.5 and rows["bed"]["precision@0.25"] == 1.0
    # one bed at distance 0 and one with no bed predicted: the median of {0, inf} is inf -> None
    assert rows["bed"]["median_center_distance"] is None


def test_per_class_table_lists_every_class_in_percent(build):
    config = ScoreConfig(embedder=build.embedder())
    gt = build.graph(build.four(), [])
    rows = rows_of([score_scene(build.graph(build.four()[:3], []), gt, config)], config)
    lines = format_per_class_table(rows).splitlines()
    assert len(lines) == 2 + 4
    lamp = next(line for line in lines if line.startswith("lamp"))
    assert lamp.split() == ["lamp", "|", "1", "0", "|", "0.0", "-", "|", "-"]
    chair = next(line for line in lines if line.startswith("chair"))
    assert chair.split()[-4:] == ["100.0", "100.0", "|", "0.00"]
