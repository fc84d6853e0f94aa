"""Query latency of ``QueryEngine`` (issue #8): one big graph, and search over many graphs.

Single graph: 100 objects, 1,000 relationships (3DSSG labels / predicates). Target: a warm
query (embeddings cached) <= 20 ms on CPU. Baselines measured in the same run: the first,
un-cached query on a fresh embedder (every label, predicate and phrase gets embedded) and a
naive per-relationship Python loop over cached vectors.

Cross-graph: ``search`` over 1,000 stored graphs, against the naive loop of one
``query`` per graph. Writes ``bench/results/bench_query.json``.

    OMP_NUM_THREADS=1 python bench/bench_query.py            # full size
    OMP_NUM_THREADS=1 python bench/bench_query.py --quick    # small, for development
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from graphwrit3r.model.query import QueryEngine
from graphwrit3r.model.query.text_embedding import TextEmbedder
from graphwrit3r.schemas.graph import SceneGraph
from graphwrit3r.schemas.query import QueryRequest, SearchRequest
from graphwrit3r.schemas.vocab import object_classes_3dssg, predicates_3dssg

RESULTS = Path(__file__).parent / "results" / "bench_query.json"
PLANTED = [("book", "lying on", "shelf"), ("vase", "standing on", "shelf"), ("sofa", "facing", "tv")]


def make_graph(
    rng: np.random.Generator, n_objects: int, n_rels: int, graph_id: str, plant: bool
) -> SceneGraph:
    """A random graph over the 3DSSG vocabulary; ``plant`` adds the objects the queries look for."""
    classes, predicates = list(object_classes_3dssg()), list(predicates_3dssg()[1:])
    labels = [str(rng.choice(classes)) for _ in range(n_objects)]
    if plant:
        labels[:5] = ["shelf", "book", "vase", "sofa", "tv"]
    objects = [
        {
            "id": i,
            "label": label,
            "center": tuple(float(v) for v in rng.uniform(0, 8, 3)),
            "size": tuple(float(v) for v in rng.uniform(0.1, 2, 3)),
            "yaw": float(rng.uniform(-3.1, 3.1)),
        }
        for i, label in enumerate(labels)
    ]
    rels = []
    seen = set()
    if plant:
        rels += [(1, "lying on", 0), (2, "standing on", 0), (3, "facing", 4)]
        seen |= {(1, 0), (2, 0), (3, 4)}
    while len(rels) < n_rels:
        s, o = (int(v) for v in rng.integers(0, n_objects, 2))
        if s != o and (s, o) not in seen:
            seen.add((s, o))
            rels.append((s, str(rng.choice(predicates)), o))
    return SceneGraph(
        id=graph_id,
        objects=objects,
        relationships=[{"subject": s, "predicate": p, "object": o} for s, p, o in rels],
    )


def timed(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Median wall time in ms over ``repeats`` calls, and the last result."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times), result


def naive_pattern_query(
    graph: SceneGraph, embedder: TextEmbedder, predicate_phrases: list[str], obj: str
) -> list:
    """The obvious loop: per relationship, look up cached vectors and compare (same thresholds)."""
    by_id = graph.object_by_id()
    phrases = embedder.encode(predicate_phrases)
    target = embedder.encode([obj])[0]
    hits = []
    for rel in graph.relationships:
        pred_vec = embedder.encode([rel.predicate])[0]
        obj_vec = embedder.encode([by_id[rel.object].label])[0]
        p = float(max(pred_vec @ v for v in phrases))
        o = float(obj_vec @ target)
        if p >= 0.9 and o >= 0.7:
            hits.append((round((p + o) / 2, 4), rel))
    hits.sort(key=lambda h: -h[0])
    return hits


def bench_single(n_objects: int, n_rels: int, repeats: int) -> list[dict]:
    rng = np.random.default_rng(8)
    graph = make_graph(rng, n_objects, n_rels, "big", plant=True)
    shelf = QueryRequest(text="show me everything on the shelf")
    rows = []

    start = time.perf_counter()
    fresh = TextEmbedder()
    load_ms = (time.perf_counter() - start) * 1000
    cold_engine = QueryEngine(embedder=fresh)
    cold_ms, cold = timed(lambda: cold_engine.query(graph, shelf), 1)
    rows.append({"case": "model load (fresh TextEmbedder)", "ms": load_ms})
    rows.append({"case": "first query, nothing cached (baseline)", "ms": cold_ms, "baseline": True})

    engine = QueryEngine(embedder=fresh)
    engine.query(graph, shelf)
    warm_ms, warm = timed(lambda: engine.query(graph, shelf), repeats)
    assert [o.object.label for o in warm.objects[:2]] == ["book", "vase"], warm.objects[:3]
    assert warm.model_dump() == cold.model_dump()
    rows.append({"case": "text 'everything on the shelf' (warm)", "ms": warm_ms})

    pattern = QueryRequest(pattern={"subject": "couch", "predicate": "facing", "object": "television"})
    engine.query(graph, pattern)
    rows.append(
        {
            "case": "pattern couch/facing/television (warm)",
            "ms": timed(lambda: engine.query(graph, pattern), repeats)[0],
        }
    )

    label = QueryRequest(text="where is the kettle")
    first_label_ms, _ = timed(lambda: engine.query(graph, label), 1)
    rows.append({"case": "label+triplet, first (embeds the near triplets)", "ms": first_label_ms})
    rows.append(
        {
            "case": "label+triplet 'where is the kettle' (warm)",
            "ms": timed(lambda: engine.query(graph, label), repeats)[0],
        }
    )

    spatial = QueryRequest(text="everything on the shelf", within={"center": (4, 4, 1), "radius": 3.0})
    rows.append(
        {
            "case": "text + within-sphere filter (warm)",
            "ms": timed(lambda: engine.query(graph, spatial), repeats)[0],
        }
    )

    n_copies = max(3, repeats // 5)
    reread = iter([graph.model_copy(deep=True) for _ in range(n_copies)])
    reread_ms, _ = timed(lambda: engine.query(next(reread), shelf), n_copies)
    rows.append({"case": "same graph re-read from storage (deep copy)", "ms": reread_ms})
    edited = iter([graph.model_copy(update={"id": f"new{i}"}) for i in range(n_copies)])
    new_ms, _ = timed(lambda: engine.query(next(edited), shelf), n_copies)
    rows.append({"case": "new graph id, warm embeddings (re-indexed)", "ms": new_ms})

    phrases = list(cold.parsed.predicate_phrases)
    naive_ms, naive = timed(lambda: naive_pattern_query(graph, fresh, phrases, "shelf"), max(3, repeats // 5))
    assert [r.subject for _, r in naive[:2]] == [1, 2]
    rows.append({"case": "naive per-relationship loop (cached vectors)", "ms": naive_ms})
    return rows


def bench_search(n_graphs: int, n_objects: int, n_rels: int, repeats: int) -> list[dict]:
    rng = np.random.default_rng(9)
    graphs = [make_graph(rng, n_objects, n_rels, f"g{i:05d}", plant=(i % 100 == 0)) for i in range(n_graphs)]
    request = SearchRequest(text="which scans have a sofa facing a tv")
    shared = TextEmbedder.shared()  # loaded (and label strings embedded) before anything is timed
    shared.encode([*object_classes_3dssg(), *predicates_3dssg()])
    engine = QueryEngine(embedder=shared)  # default config: search matches labels, not triplets
    first_ms, _ = timed(lambda: engine.search(graphs, request), 1)
    warm_ms, result = timed(lambda: engine.search(graphs, request), repeats)
    planted = {g.id for i, g in enumerate(graphs) if i % 100 == 0}
    assert planted <= {g.graph_id for g in result.graphs}, "every planted sofa-facing-tv graph is found"
    reread = [g.model_copy(deep=True) for g in graphs]  # what a storage backend hands back per request
    reread_ms, _ = timed(lambda: engine.search(reread, request), repeats)
    fresh = [g.model_copy(update={"id": f"new-{g.id}"}) for g in graphs]
    fresh_ms, _ = timed(lambda: engine.search(fresh, request), 1)
    loop_ms, _ = timed(lambda: [engine.query(g, request) for g in graphs], max(1, repeats // 3))
    label = SearchRequest(text="couch")
    engine.search(graphs, label)
    label_ms, _ = timed(lambda: engine.search(graphs, label), repeats)
    total_rels = n_graphs * n_rels
    return [
        {"case": f"one query() per graph, {n_graphs} graphs (baseline)", "ms": loop_ms, "baseline": True},
        {"case": f"search, first call (indexes {total_rels:,} rels)", "ms": first_ms},
        {"case": "search 'sofa facing a tv' (warm)", "ms": warm_ms, "matched": result.matched},
        {"case": "same, graphs re-read from storage (copies)", "ms": reread_ms},
        {"case": "same, 1,000 new graph ids (re-indexed)", "ms": fresh_ms},
        {"case": "search 'couch' label mode (warm, labels only)", "ms": label_ms},
    ]


def print_table(title: str, rows: list[dict]) -> None:
    base = next(r["ms"] for r in rows if r.get("baseline"))
    print(f"\n{title}")
    print(f"{'case':<52} {'ms':>10} {'vs baseline':>12}")
    for row in rows:
        row["ratio_vs_baseline"] = base / row["ms"] if row["ms"] else float("inf")
        print(f"{row['case']:<52} {row['ms']:>10.2f} {row['ratio_vs_baseline']:>11.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes for development")
    args = parser.parse_args()
    if args.quick:
        single = (100, 1000, 10)
        search = (100, 30, 100, 3)
    else:
        single = (100, 1000, 50)
        search = (1000, 30, 100, 5)
    single_rows = bench_single(*single)
    print_table(
        f"single graph: {single[0]} objects, {single[1]} relationships (median of {single[2]})", single_rows
    )
    search_rows = bench_search(*search)
    print_table(f"search: {search[0]} graphs x ({search[1]} objects, {search[2]} relationships)", search_rows)
    warm = next(r["ms"] for r in single_rows if r["case"].startswith("text 'everything"))
    print(
        f"\ntarget: warm single-graph query <= 20 ms -> {warm:.2f} ms ({'met' if warm <= 20 else 'MISSED'})"
    )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "benchmark": "bench_query",
                "quick": args.quick,
                "machine": {
                    "python": platform.python_version(),
                    "processor": platform.processor() or platform.machine(),
                },
                "single_graph": {
                    "objects": single[0],
                    "relationships": single[1],
                    "repeats": single[2],
                    "rows": single_rows,
                },
                "search": {
                    "graphs": search[0],
                    "objects": search[1],
                    "relationships": search[2],
                    "rows": search_rows,
                },
                "target_ms": 20.0,
                "warm_query_ms": warm,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
