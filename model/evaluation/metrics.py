"""Per-scene scene-graph scores (3DSSG recall protocol + SpatialLM detection F1) and their summary.

Protocol, precisely:

* Matching: Hungarian on 3D IoU of the yaw-oriented boxes (see :mod:`matching`); ground
  truth left unmatched gets rank infinity in every recall below.
* Objects: each ground-truth label is mapped to its vocabulary class (exact match, else
  the most similar class); a matched prediction's label gives a softmax score vector over
  the vocabulary, and the rank of the true class in it is the object's rank (ties count
  against the prediction). R@k = share of ground-truth objects with rank <= k.
* Predicates, per edge: for a matched pair the predicted relationships between the two
  matched predictions give ``score[c] = max_r conf_r * softmax_r(c)`` over the real
  predicates and ``score[none] = 1 - max_r conf_r`` (1 when nothing was predicted, so a
  missing edge ranks every real predicate last). Multi-predicate edges and ``none`` edges
  follow :class:`ScoreConfig` (``multi_predicate``, ``include_none``).
* Triplets, per edge: the rank of (subject class, predicate, object class) among all
  |objects| x |predicates| x |objects| products of the three score vectors.
* Detection F1 at each IoU threshold: per scene, Hungarian matching on IoU (within the same
  top-1 class when ``class_aware_detection``), TP = matched pairs at IoU >= threshold,
  F1 = 2 TP / (#pred + #gt); a scene with neither predictions nor ground truth scores 1.
* Label accuracy: share of matched objects whose predicted label's top-1 class is the true class.

``summarize`` averages F1 over scenes (SpatialLM) and pools the recalls and label accuracy
over all objects / edges of all scenes (3DSSG).
"""

from __future__ import annotations

import math
import threading
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.geometry.iou import iou_matrix
from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.vocab import object_classes_3dssg, predicates_3dssg

from .config import MultiPredicate, ScoreConfig
from .matching import detection_matches, match_objects
from .per_class import ClassCounts, scene_class_counts
from .semantic import Embedder, VocabularyScorer, normalize_text, pessimistic_rank, triplet_rank

INF = math.inf
NONE_PREDICATE = "none"


class ScoringError(ValueError):
    """A scene the scorer refuses (e.g. too many pairs to rank). ``code`` is stable and machine-readable."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


@dataclass
class SceneScores:
    """Everything one scene contributes to a summary. Ranks are 1-based; ``inf`` means missed."""

    scene_id: str
    num_gt_objects: int
    num_pred_objects: int
    num_matched: int
    label_correct: int
    true_positives: dict[float, int] = field(default_factory=dict)
    f1: dict[float, float] = field(default_factory=dict)
    object_ranks: list[float] = field(default_factory=list)
    predicate_ranks: list[float] = field(default_factory=list)
    triplet_ranks: list[float] = field(default_factory=list)
    per_class: dict[str, ClassCounts] = field(default_factory=dict)  # see :mod:`per_class`
    predicate_classes: list[int] = field(default_factory=list)  # vocabulary index of each predicate_ranks entry
    pred_evidence: list[float | None] = field(default_factory=list)  # grounding evidence of each prediction
    pred_hits: list[bool] = field(default_factory=list)  # each prediction a true positive at the first IoU threshold

    @property
    def label_accuracy(self) -> float:
        return self.label_correct / self.num_matched if self.num_matched else math.nan

    @staticmethod
    def recall(ranks: Sequence[float], k: int) -> float:
        """Share of ranks <= k (NaN when there is nothing to rank)."""
        return sum(r <= k for r in ranks) / len(ranks) if ranks else math.nan

    def to_dict(self, config: ScoreConfig | None = None) -> dict:
        """JSON-ready per-scene record: counts, metrics at the configured k, and the raw ranks."""
        config = config or ScoreConfig()
        return {
            "scene_id": self.scene_id,
            "num_gt_objects": self.num_gt_objects,
            "num_pred_objects": self.num_pred_objects,
            "num_matched": self.num_matched,
            "label_correct": self.label_correct,
            "true_positives": {f"{t:g}": v for t, v in self.true_positives.items()},
            "metrics": _json_floats(summarize([self], config)),
            "object_ranks": _json_ranks(self.object_ranks),
            "predicate_ranks": _json_ranks(self.predicate_ranks),
            "triplet_ranks": _json_ranks(self.triplet_ranks),
            "per_class": {name: counts.to_dict() for name, counts in self.per_class.items()},
            "predicate_classes": list(self.predicate_classes),
            "pred_evidence": list(self.pred_evidence),
            "pred_hits": [bool(h) for h in self.pred_hits],
        }

    @classmethod
    def from_dict(cls, data: dict) -> SceneScores:
        """Inverse of :meth:`to_dict` (F1 is recomputed from the stored counts)."""

        def ranks(key: str) -> list[float]:
            return [INF if r is None else float(r) for r in data.get(key, [])]

        tps = {float(t): int(v) for t, v in data.get("true_positives", {}).items()}
        n_gt, n_pred = int(data["num_gt_objects"]), int(data["num_pred_objects"])
        return cls(
            scene_id=str(data["scene_id"]),
            num_gt_objects=n_gt,
            num_pred_objects=n_pred,
            num_matched=int(data["num_matched"]),
            label_correct=int(data["label_correct"]),
            true_positives=tps,
            f1={t: _f1(tp, n_pred, n_gt) for t, tp in tps.items()},
            object_ranks=ranks("object_ranks"),
            predicate_ranks=ranks("predicate_ranks"),
            triplet_ranks=ranks("triplet_ranks"),
            per_class={name: ClassCounts.from_dict(c) for name, c in data.get("per_class", {}).items()},
            predicate_classes=[int(c) for c in data.get("predicate_classes", [])],
            pred_evidence=list(data.get("pred_evidence", [])),
            pred_hits=[bool(h) for h in data.get("pred_hits", [])],
        )


def _json_ranks(ranks: Iterable[float]) -> list[int | None]:
    return [None if math.isinf(r) else int(r) for r in ranks]


def _json_floats(values: dict[str, float]) -> dict[str, float | None]:
    return {k: (None if math.isnan(v) else v) for k, v in values.items()}


def _f1(tp: int, n_pred: int, n_gt: int) -> float:
    return 1.0 if n_pred + n_gt == 0 else 2.0 * tp / (n_pred + n_gt)


_SCORERS: dict[tuple, VocabularyScorer] = {}
_SCORERS_LOCK = threading.Lock()
_MAX_SCORERS = 16


def _scorer(vocabulary: tuple[str, ...], embedder: Embedder | None, temperature: float) -> VocabularyScorer:
    """One cached scorer per (vocabulary, embedder, temperature): vocab embeddings are computed once."""
    if embedder is None:
        from graphwrit3r.model.query.text_embedding import TextEmbedder

        embedder = TextEmbedder.shared()
    key = (vocabulary, id(embedder), temperature)
    with _SCORERS_LOCK:
        scorer = _SCORERS.get(key)
        if scorer is None or scorer._embedder is not embedder:
            scorer = VocabularyScorer(vocabulary, embedder, temperature)
            while len(_SCORERS) >= _MAX_SCORERS:  # bounded: drop the oldest
                del _SCORERS[next(iter(_SCORERS))]
            _SCORERS[key] = scorer
        return scorer


def _vocabularies(config: ScoreConfig) -> tuple[tuple[str, ...], tuple[str, ...], int]:
    objects = config.object_vocabulary or object_classes_3dssg()
    predicates = config.predicate_vocabulary or predicates_3dssg()
    keys = [normalize_text(p) for p in predicates]
    if NONE_PREDICATE not in keys:
        raise ValueError('predicate_vocabulary must contain "none"')
    return tuple(objects), tuple(predicates), keys.index(NONE_PREDICATE)


def score_scene(pred: SceneGraph, gt: SceneGraph, config: ScoreConfig | None = None) -> SceneScores:
    """Score one predicted scene graph against its ground truth (no model needed)."""
    config = config or ScoreConfig()
    object_vocab, predicate_vocab, none_index = _vocabularies(config)
    objects = _scorer(object_vocab, config.embedder, config.temperature)
    predicates = _scorer(predicate_vocab, config.embedder, config.temperature)

    gt_boxes = [Box.from_object(o) for o in gt.objects]
    pred_boxes = [Box.from_object(o) for o in pred.objects]
    iou = iou_matrix(gt_boxes, pred_boxes)
    matching = match_objects(iou, gt_boxes, pred_boxes, config.max_center_distance)

    gt_class = objects.best([o.label for o in gt.objects])
    pred_probs = objects.probabilities([o.label for o in pred.objects])
    pred_top1 = pred_probs.argmax(axis=1) if len(pred_probs) else np.zeros(0, dtype=np.int64)

    object_ranks: list[float] = []
    label_correct = 0
    for g, p in enumerate(matching.gt_to_pred):
        if p < 0:
            object_ranks.append(INF)
            continue
        rank = pessimistic_rank(pred_probs[p], int(gt_class[g]))
        object_ranks.append(float(rank))
        label_correct += rank == 1

    scores = SceneScores(
        scene_id=gt.id,
        num_gt_objects=len(gt.objects),
        num_pred_objects=len(pred.objects),
        num_matched=matching.num_matched,
        label_correct=label_correct,
        object_ranks=object_ranks,
    )
    same_class = (gt_class[:, None] == pred_top1[None, :]) if config.class_aware_detection else None
    for k, threshold in enumerate(config.iou_thresholds):
        hits = detection_matches(iou, threshold, same_class)
        tp = int(hits.sum())
        if k == 0:
            scores.pred_hits = hits.tolist()
            scores.pred_evidence = [o.evidence for o in pred.objects]
        scores.true_positives[threshold] = tp
        scores.f1[threshold] = _f1(tp, len(pred.objects), len(gt.objects))
    scores.per_class = scene_class_counts(
        iou, gt_boxes, pred_boxes, gt_class, pred_top1, object_vocab, config.iou_thresholds
    )

    _score_edges(scores, pred, gt, matching.gt_to_pred, gt_class, pred_probs, predicates, none_index, config)
    return scores


def _score_edges(
    scores: SceneScores,
    pred: SceneGraph,
    gt: SceneGraph,
    gt_to_pred: np.ndarray,
    gt_class: np.ndarray,
    pred_probs: np.ndarray,
    predicates: VocabularyScorer,
    none_index: int,
    config: ScoreConfig,
) -> None:
    """Fill the predicate and triplet ranks of ``scores`` (per-edge 3DSSG ranking)."""
    gt_edges = _ground_truth_edges(gt, predicates, none_index, config.include_none, config.max_none_edges)
    pair_scores = _PredictedPairs(pred, predicates, none_index)
    for (g_s, g_o), true_predicates in gt_edges.items():
        p_s, p_o = int(gt_to_pred[g_s]), int(gt_to_pred[g_o])
        pred_ranks: list[float] = []
        triplet_ranks: list[float] = []
        if p_s < 0 or p_o < 0:
            pred_ranks = [INF] * len(true_predicates)
            triplet_ranks = [INF] * len(true_predicates)
        else:
            vector = pair_scores.vector(p_s, p_o)
            for p in true_predicates:
                pred_ranks.append(float(pessimistic_rank(vector, p)))
                triplet_ranks.append(
                    float(
                        triplet_rank(
                            pred_probs[p_s], vector, pred_probs[p_o], int(gt_class[g_s]), p, int(gt_class[g_o])
                        )
                    )
                )
        if config.multi_predicate is MultiPredicate.EACH:
            scores.predicate_ranks.extend(pred_ranks)
            scores.predicate_classes.extend(true_predicates)
            scores.triplet_ranks.extend(triplet_ranks)
        elif config.multi_predicate is MultiPredicate.BEST:
            scores.predicate_classes.append(true_predicates[int(np.argmin(pred_ranks))])
            scores.predicate_ranks.append(min(pred_ranks))
            scores.triplet_ranks.append(min(triplet_ranks))
        else:
            scores.predicate_classes.append(true_predicates[int(np.argmax(pred_ranks))])
            scores.predicate_ranks.append(max(pred_ranks))
            scores.triplet_ranks.append(max(triplet_ranks))


def _ground_truth_edges(
    gt: SceneGraph, predicates: VocabularyScorer, none_index: int, include_none: bool, max_none_edges: int
) -> dict[tuple[int, int], list[int]]:
    """(subject index, object index) -> sorted predicate class ids; explicit ``none`` edges are dropped."""
    index = {o.id: i for i, o in enumerate(gt.objects)}
    classes = predicates.best([r.predicate for r in gt.relationships])
    edges: dict[tuple[int, int], set[int]] = defaultdict(set)
    for rel, cls in zip(gt.relationships, classes, strict=True):
        if int(cls) != none_index:
            edges[(index[rel.subject], index[rel.object])].add(int(cls))
    result = {pair: sorted(preds) for pair, preds in edges.items()}
    if include_none:
        n = len(gt.objects)
        wanted = n * (n - 1) - len(result)
        if wanted > max_none_edges:
            raise ScoringError(
                "too_many_pairs", f"{wanted} 'none' edges to rank exceed max_none_edges={max_none_edges}"
            )
        for s in range(n):
            for o in range(n):
                if s != o and (s, o) not in result:
                    result[(s, o)] = [none_index]
    return result


class _PredictedPairs:
    """Predicate score vectors of the predicted graph, per ordered pair of predicted objects."""

    def __init__(self, pred: SceneGraph, predicates: VocabularyScorer, none_index: int) -> None:
        self._size = len(predicates.vocabulary)
        self._none = none_index
        self._real = np.array([i for i in range(self._size) if i != none_index], dtype=np.int64)
        index = {o.id: i for i, o in enumerate(pred.objects)}
        self._by_pair: dict[tuple[int, int], list[tuple[int, float]]] = defaultdict(list)
        texts = [r.predicate for r in pred.relationships]
        self._probs = predicates.probabilities(texts, columns=self._real) if texts else None
        self._is_none = [predicates.exact_index(t) == none_index for t in texts]
        for row, rel in enumerate(pred.relationships):
            conf = 1.0 if rel.confidence is None else float(rel.confidence)
            self._by_pair[(index[rel.subject], index[rel.object])].append((row, conf))

    def vector(self, p_s: int, p_o: int) -> np.ndarray:
        vector = np.zeros(self._size)
        best_conf = 0.0
        for row, conf in self._by_pair.get((p_s, p_o), []):
            if self._is_none[row]:
                continue  # an explicit "none" prediction is the same as predicting nothing
            vector[self._real] = np.maximum(vector[self._real], conf * self._probs[row])
            best_conf = max(best_conf, conf)
        vector[self._none] = 1.0 - best_conf
        return vector


def summarize(scores: Sequence[SceneScores], config: ScoreConfig | None = None) -> dict[str, float]:
    """Dataset-level numbers: F1 averaged over scenes; recalls and label accuracy pooled (NaN if empty)."""
    config = config or ScoreConfig()
    out: dict[str, float] = {}
    for t in config.iou_thresholds:
        values = [s.f1[t] for s in scores if t in s.f1]
        out[f"f1@{t:g}"] = float(np.mean(values)) if values else math.nan
    matched = sum(s.num_matched for s in scores)
    out["label_acc"] = sum(s.label_correct for s in scores) / matched if matched else math.nan
    object_ranks = [r for s in scores for r in s.object_ranks]
    predicate_ranks = [r for s in scores for r in s.predicate_ranks]
    triplet_ranks = [r for s in scores for r in s.triplet_ranks]
    for k in config.object_ks:
        out[f"obj_r@{k}"] = SceneScores.recall(object_ranks, k)
    for k in config.predicate_ks:
        out[f"pred_r@{k}"] = SceneScores.recall(predicate_ranks, k)
    for k in config.triplet_ks:
        out[f"triplet_r@{k}"] = SceneScores.recall(triplet_ranks, k)
    return out


def summarize_per_predicate(scores: Sequence[SceneScores], config: ScoreConfig | None = None) -> dict[str, dict[str, float]]:
    """Predicate recall per ground-truth predicate: edges, and R@k for each ``predicate_ks`` (pooled)."""
    config = config or ScoreConfig()
    _, predicate_vocab, _ = _vocabularies(config)
    ranks: dict[int, list[float]] = defaultdict(list)
    for s in scores:
        for cls, rank in zip(s.predicate_classes, s.predicate_ranks, strict=True):
            ranks[cls].append(rank)
    out = {}
    for cls in sorted(ranks):
        row: dict[str, float] = {"edges": len(ranks[cls])}
        for k in config.predicate_ks:
            row[f"r@{k}"] = SceneScores.recall(ranks[cls], k)
        out[predicate_vocab[cls]] = row
    return out
