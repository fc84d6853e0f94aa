"""The end-to-end benchmark's code path, with a tiny random model and a small room, so it cannot rot."""

from __future__ import annotations

import json


def test_bench_e2e_tiny_times_warm_room_cold_start_and_server_start(tmp_path, load_bench):
    module = load_bench("bench_e2e")
    report = module.main(["--tiny", "--points", "3000", "--rounds", "1", "--cold-rounds", "1", "--server-rounds", "1",
                          "--max-new-tokens", "64", "--out", str(tmp_path)])
    written = json.loads((tmp_path / "bench_e2e.json").read_text())
    assert 0 < written["points"] <= 3000 and written["model"] == report["model"]
    for name in ("default", "baseline"):
        warm = written["warm"][name]
        assert warm["seconds"] > 0
        assert {"voxelize", "encode", "decode"} <= set(warm["stages_ms"])
    cold = written["cold"]
    assert set(cold["seconds"]) == {"python -c 'import torch'", "first request"}
    assert all(s > 0 for s in cold["seconds"].values())
    assert set(cold["stages_s"]) == {"import_torch", "import_graphwrit3r_model", "from_pretrained", "first_generate"}
    served = written["server"]
    assert set(served) == {"import_torch", "ready", "first_request", "second_request"}
    assert all(s > 0 for s in served.values())


def test_same_graph_ignores_identity_timings_and_confidence_noise_but_not_content(load_bench):
    from graphwrit3r.schemas.graph import Relationship, SceneGraph, SceneObject

    module = load_bench("bench_e2e")
    objects = [SceneObject(id=i, label=label, center=(2.0 * i, 0.0, 0.4), size=(0.6, 0.6, 0.8), yaw=0.0)
               for i, label in enumerate(("chair", "table"))]
    graph = SceneGraph(id="a", objects=objects,
                       relationships=[Relationship(subject=0, predicate="standing on", object=1, confidence=0.77914)])
    noisy = graph.model_copy(deep=True, update={"id": "b"})
    noisy.relationships[0].confidence = 0.7791415  # another decoder's float rounding
    assert module.same_graph(graph, noisy)
    moved = graph.model_copy(deep=True)
    moved.relationships[0].confidence = 0.79
    assert not module.same_graph(graph, moved)
    relabelled = graph.model_copy(deep=True)
    relabelled.objects[0].label = "sofa"
    assert not module.same_graph(graph, relabelled)
