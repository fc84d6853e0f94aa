"""The evidence filter, pooled precision / recall and the calibration table of ``graphwrit3r eval``."""

import numpy as np
import pytest

from graphwrit3r.model.evaluation.grounding import (
    calibration,
    detection_counts,
    filter_by_evidence,
    format_grounding,
)
from graphwrit3r.model.evaluation.matching import detection_matches, detection_true_positives
from graphwrit3r.model.evaluation.metrics import SceneScores
from graphwrit3r.schemas.graph import Relationship, SceneGraph, SceneObject


def _obj(i, evidence):
    return SceneObject(id=i, label="chair", center=(i, 0, 0.4), size=(0.5, 0.5, 0.8), yaw=0.0, evidence=evidence)


def test_filter_drops_weak_objects_with_their_edges_and_keeps_unscored_ones():
    graph = SceneGraph(
        objects=[_obj(0, 0.9), _obj(1, 0.1), _obj(2, None)],
        relationships=[Relationship(subject=0, predicate="close by", object=1),
                       Relationship(subject=2, predicate="close by", object=0)],
    )
    kept = filter_by_evidence(graph, 0.4)
    assert [o.id for o in kept.objects] == [0, 2]
    assert [(r.subject, r.object) for r in kept.relationships] == [(2, 0)]


def _scores(evidence, hits, n_gt):
    return SceneScores("s", n_gt, len(evidence), int(sum(hits)), 0, true_positives={0.25: int(sum(hits))},
                       pred_evidence=list(evidence), pred_hits=list(hits))


def test_counts_and_calibration():
    scores = [_scores([0.05, 0.95, 0.92, 0.5], [False, True, True, False], 4), _scores([1.0], [True], 2)]
    counts = detection_counts(scores, 0.25)
    assert counts["precision"] == pytest.approx(3 / 5) and counts["recall"] == pytest.approx(3 / 6)
    rows = {row["bin"][0]: row for row in calibration(scores)}
    assert rows[0.0]["predictions"] == 1 and rows[0.0]["true_positive_share"] == 0.0
    assert rows[0.9]["predictions"] == 3 and rows[0.9]["true_positive_share"] == 1.0  # 1.0 falls in the last bin
    assert rows[0.3]["true_positive_share"] is None
    text = format_grounding({"pcd": counts | {"f1": 0.5}}, calibration(scores))
    assert "60.0" in text and "0.9-1.0" in text


def test_detection_matches_agree_with_the_count():
    rng = np.random.default_rng(0)
    for _ in range(20):
        iou = rng.random((4, 6)) * (rng.random((4, 6)) < 0.4)
        hits = detection_matches(iou, 0.25)
        assert hits.shape == (6,) and int(hits.sum()) == detection_true_positives(iou, 0.25)
    assert detection_matches(np.zeros((0, 3)), 0.25).tolist() == [False, False, False]
