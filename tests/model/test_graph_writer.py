"""End-to-end decoding with a tiny random-weight model: always-valid output under every limit.

A random model writes boxes the scan does not support, so these tests keep every decoded object
(``min_evidence=None``); grounding itself is tested in test_graph_writer_grounding.py.
"""

from __future__ import annotations

import json

import pytest

from graphwrit3r.model import GenerationCancelled, GraphWriter
from graphwrit3r.schemas import GenerateOptions, GivenObject, RelationPass, SceneGraph

from .conftest import random_room, splats_from


def _final(writer, **kwargs):
    events = list(writer.stream(**kwargs))
    assert events[-1].type == "graph"
    return events, events[-1].data


def test_fifty_random_scenes_always_give_valid_graphs(tiny_writer):
    for seed in range(50):
        options = GenerateOptions(
            min_evidence=None,
            temperature=1.0 + (seed % 3) * 0.5,
            seed=seed,
            max_objects=[0, 1, 3, 8, 20][seed % 5],
            max_relationships=[0, 2, 10][seed % 3],
            max_new_tokens=[16, 40, 120, 300][seed % 4],
            merge_iou=[None, 0.25][seed % 2],
            relation_pass=list(RelationPass)[(seed // 2) % 2],
        )
        _, data = _final(tiny_writer, point_cloud=random_room(seed, n=300), options=options)
        text = data["text"]
        if data["tokens"] < options.max_new_tokens:  # closed by the grammar, not cut by the budget
            documents = [json.loads(line) for line in text.split("\n")]  # a second line: the relationships pass
            assert set(documents[0]) == {"objects", "relationships"}
            assert [set(d) for d in documents[1:]] in ([], [{"relationships"}]) and text.count('"relationships"') == len(documents)
        graph = SceneGraph.model_validate(data["graph"])
        ids = {o.id for o in graph.objects}
        if options.merge_iou is None:
            assert ids == set(range(len(graph.objects)))
        else:  # merged repeats leave gaps; the rest keep their decode order
            assert [o.id for o in graph.objects] == sorted(ids)
        assert len(graph.objects) <= options.max_objects
        assert len(graph.relationships) <= options.max_relationships
        assert data["tokens"] <= options.max_new_tokens
        for rel in graph.relationships:
            assert rel.subject in ids and rel.object in ids and rel.subject != rel.object
        for obj in graph.objects:
            assert obj.confidence is not None and 0.0 <= obj.confidence <= 1.0


def test_token_budget_closes_json_cleanly(tiny_writer):
    options = GenerateOptions(min_evidence=None, temperature=1.5, seed=3, max_new_tokens=150, max_objects=50)
    _, data = _final(tiny_writer, point_cloud=random_room(1, n=300), options=options)
    assert data["tokens"] <= 150
    json.loads(data["text"])  # a complete document, not a truncated one


def test_vocabularies_are_obeyed(tiny_writer):
    labels, predicates = set(), set()
    for seed in range(12):
        options = GenerateOptions(
            min_evidence=None,
            labels=["chair", "table"], predicates=["next to"], temperature=1.5, seed=seed, max_objects=6, max_new_tokens=400
        )
        graph = tiny_writer.generate(point_cloud=random_room(2, n=300), options=options)
        labels |= {o.label for o in graph.objects}
        predicates |= {r.predicate for r in graph.relationships}
    assert labels, "a random model under a label vocabulary still decodes objects"
    assert labels <= {"chair", "table"}
    assert predicates <= {"next to"}


def test_batch_of_three_equals_one_by_one(tiny_writer):
    options = {"max_objects": 4, "max_relationships": 4, "max_new_tokens": 200, "min_evidence": None}
    scenes = [random_room(s, n=200 + 100 * s) for s in range(3)]
    single = [tiny_writer.generate(point_cloud=s, options=options) for s in scenes]
    batch = tiny_writer.generate_batch([{"point_cloud": s, "options": options} for s in scenes])
    for a, b in zip(single, batch, strict=True):
        assert [o.model_dump() for o in a.objects] == [o.model_dump() for o in b.objects]
        assert [r.model_dump() for r in a.relationships] == pytest.approx([r.model_dump() for r in b.relationships])


def test_save_load_round_trip_gives_identical_outputs(tiny_writer, tmp_path):
    options = {"max_objects": 3, "max_new_tokens": 150, "min_evidence": None}
    cloud = random_room(5, n=300)
    before = tiny_writer.generate(point_cloud=cloud, options=options)
    again = GraphWriter.from_pretrained(tiny_writer.save_pretrained(tmp_path / "copy"), device="cpu")
    after = again.generate(point_cloud=cloud, options=options)
    assert before.model_dump(exclude={"id", "created_at", "timings_ms"}) == after.model_dump(
        exclude={"id", "created_at", "timings_ms"}
    )


def test_relation_only_mode_keeps_given_objects(tiny_writer):
    given = [
        GivenObject(id=10, label="table", center=(1, 1, 0.4), size=(1, 0.6, 0.8)),
        GivenObject(id=20, label="chair", center=(1.5, 1, 0.45), size=(0.5, 0.5, 0.9), yaw=0.5),
        GivenObject(id=30, label="floor", center=(2, 2, 0.0), size=(4, 4, 0.05)),
    ]
    options = GenerateOptions(min_evidence=None, objects=given, temperature=1.0, seed=2, max_relationships=5, max_new_tokens=200)
    graph = tiny_writer.generate(point_cloud=random_room(3, n=300), options=options)
    assert [o.id for o in graph.objects] == [10, 20, 30]
    assert graph.objects[1].center == (1.5, 1, 0.45)
    for rel in graph.relationships:
        assert rel.subject in (10, 20, 30) and rel.object in (10, 20, 30) and rel.subject != rel.object


def test_stream_event_order_and_contents(tiny_writer):
    options = GenerateOptions(min_evidence=None, temperature=1.0, seed=4, max_objects=3, max_relationships=3, max_new_tokens=300)
    cloud = random_room(4, n=300)
    events, data = _final(tiny_writer, point_cloud=cloud, gaussians=splats_from(cloud), options=options)
    types = [e.type for e in events]
    assert types[:3] == ["stage"] * 3 and [e.data["stage"] for e in events[:3]] == ["voxelize", "encode", "decode"]
    streamed = [e.data["object"] for e in events if e.type == "object"]
    graph = SceneGraph.model_validate(data["graph"])
    assert streamed == [o.model_dump(mode="json") for o in graph.objects]
    last_object = max((i for i, t in enumerate(types) if t == "object"), default=-1)
    first_rel = min((i for i, t in enumerate(types) if t == "relationship"), default=len(types))
    assert last_object < first_rel
    assert {i.modality for i in graph.inputs} == {"point_cloud", "gaussians"}


def test_the_graph_event_holds_the_graph_and_elements_are_json_once(tiny_writer):
    """In the process the graph stays a model (serialised only at storage and the wire); the streamed
    elements are the graph's own elements as JSON, not re-parsed copies."""
    options = GenerateOptions(min_evidence=None, temperature=1.0, seed=4, max_objects=3, max_relationships=3, max_new_tokens=300)
    events, data = _final(tiny_writer, point_cloud=random_room(4, n=300), options=options)
    assert isinstance(data["graph"], SceneGraph)
    assert [e.data["relationship"] for e in events if e.type == "relationship"] == [
        r.model_dump(mode="json") for r in data["graph"].relationships
    ]
    assert all(isinstance(e.data["object"], dict) for e in events if e.type == "object")


def test_should_stop_cancels(tiny_writer):
    with pytest.raises(GenerationCancelled):
        tiny_writer.generate(point_cloud=random_room(0, n=200), should_stop=lambda: True)


def test_turned_scan_is_decoded_aligned_and_returned_in_its_own_frame(tiny_writer):
    """With ``align_walls`` the model reads the scan turned onto its walls, and every box is turned back."""
    from graphwrit3r.model.preprocess.wall_alignment import scan_wall_alignment
    from graphwrit3r.model.synth import SynthConfig, generate_scene, scene_seed

    cloud = generate_scene(scene_seed("test", 4), SynthConfig(make_gaussians=False, min_points=3000, max_points=4000)).point_cloud
    alignment = scan_wall_alignment(cloud, None)
    assert abs(alignment.angle) > 0.5, "test room 4 is turned by about 40 degrees"
    limits = {"temperature": 1.0, "seed": 0, "max_objects": 4, "max_relationships": 2, "max_new_tokens": 300, "merge_iou": None}
    events, data = _final(tiny_writer, point_cloud=cloud, options=GenerateOptions(min_evidence=None, **limits))
    graph = SceneGraph.model_validate(data["graph"])
    assert graph.objects
    assert [e.data["object"] for e in events if e.type == "object"] == [o.model_dump(mode="json") for o in graph.objects]
    as_aligned = tiny_writer.generate(point_cloud=alignment.point_cloud(cloud), options=GenerateOptions(align_walls=False, min_evidence=None, **limits))
    assert [o.id for o in as_aligned.objects] == [o.id for o in graph.objects]
    for turned_back, obj in zip((alignment.object_to_input(o) for o in as_aligned.objects), graph.objects, strict=True):
        assert turned_back.center == pytest.approx(obj.center)
        assert turned_back.yaw == pytest.approx(obj.yaw)
        assert turned_back.size == obj.size and turned_back.label == obj.label
    assert graph.relationships == as_aligned.relationships

    given = [GivenObject(id=7, label="chair", center=(2.0, 1.0, 0.45), size=(0.5, 0.5, 0.9), yaw=0.3),
             GivenObject(id=8, label="floor", center=(2.0, 2.0, 0.0), size=(4, 4, 0.05))]
    kept = tiny_writer.generate(point_cloud=cloud, options=GenerateOptions(min_evidence=None, objects=given, max_relationships=2, max_new_tokens=200))
    assert [(o.id, o.center, o.yaw) for o in kept.objects] == [(7, (2.0, 1.0, 0.45), 0.3), (8, (2.0, 2.0, 0.0), 0.0)]


def test_separate_relation_pass_relates_the_kept_objects(tiny_writer):
    """The relationships pass reads the merged objects, so its edges name kept ids (gaps included)."""
    related_with_gaps = 0
    for seed in range(40):
        options = GenerateOptions(
            min_evidence=None,
            temperature=0.7, seed=seed, max_objects=6, max_relationships=6, max_new_tokens=600,
            labels=["chair", "table"], predicates=["next to"], merge_iou=0.0,
        )
        cloud = random_room(seed, n=300)
        events, data = _final(tiny_writer, point_cloud=cloud, options=options)
        graph = SceneGraph.model_validate(data["graph"])
        ids = [o.id for o in graph.objects]
        stages = [e.data["stage"] for e in events if e.type == "stage"]
        assert stages[:3] == ["voxelize", "encode", "decode"]
        if "relate" in stages:
            assert stages[3:] == ["relate"] and len(ids) >= 2 and "relate" in graph.timings_ms
        else:
            assert not graph.relationships
        types = [e.type for e in events]
        if "relationship" in types:
            assert max(i for i, t in enumerate(types) if t == "object") < types.index("relationship")
        streamed = [e.data["relationship"] for e in events if e.type == "relationship"]
        assert streamed == [r.model_dump(mode="json") for r in graph.relationships]
        for rel in graph.relationships:
            assert rel.subject in ids and rel.object in ids and rel.subject != rel.object
        lines = data["text"].split("\n")
        assert json.loads(lines[0])["relationships"] == []  # the objects pass writes none
        if "relate" in stages:
            assert lines[1].count('"relationships"') == 1, lines[1]
            assert len(json.loads(lines[1])["relationships"]) >= len(graph.relationships)
        progress = [e.data["tokens"] for e in events if e.type == "progress"]
        assert progress == sorted(progress) and progress[-1] == data["tokens"] <= options.max_new_tokens
        joint = tiny_writer.generate(point_cloud=cloud, options=options.model_copy(update={"relation_pass": "joint"}))
        assert [o.model_dump() for o in joint.objects] == [o.model_dump() for o in graph.objects]
        related_with_gaps += bool(graph.relationships) and ids != list(range(len(ids)))
    assert related_with_gaps, "some seed merges a repeat and still relates the objects left"


def test_the_model_writes_only_its_trained_words_unless_asked_for_open_text(tiny_writer):
    labels = set(tiny_writer.config.trained_labels)
    predicates = set(tiny_writer.config.trained_predicates)
    assert len(labels) == 160 and "standing on" in predicates and "none" not in predicates
    closed_labels, closed_predicates, open_labels = set(), set(), set()
    for seed in range(8):
        cloud = random_room(seed, n=300)
        options = GenerateOptions(min_evidence=None, temperature=1.5, seed=seed, max_objects=5, max_relationships=5, max_new_tokens=400)
        graph = tiny_writer.generate(point_cloud=cloud, options=options)
        closed_labels |= {o.label for o in graph.objects}
        closed_predicates |= {r.predicate for r in graph.relationships}
        graph = tiny_writer.generate(point_cloud=cloud, options=options.model_copy(update={"open_vocabulary": True}))
        open_labels |= {o.label for o in graph.objects}
    assert closed_labels and closed_labels <= labels and closed_predicates <= predicates
    assert open_labels - labels, "a random model writing free text leaves the trained labels"


def test_relationship_ids_survive_merging_in_either_pass(tiny_writer, monkeypatch):
    """A scripted decoder writes a chair twice: edges end on the kept chair, in both relation passes."""
    import graphwrit3r.model.graph_writer as graph_writer
    from graphwrit3r.model.generation.decoding import DecodeResult
    from graphwrit3r.schemas import BinnedObject, BinnedRelationship

    chair = BinnedObject(id=0, label="chair", center=(100, 100, 20), size=(20, 20, 36), yaw=0)
    table = BinnedObject(id=2, label="table", center=(160, 100, 16), size=(40, 24, 32), yaw=0)
    decoded = [chair, chair.model_copy(update={"id": 1}), table]
    second_prompts = []

    def scripted_decode(llm, gtok, requests, **kwargs):
        for i, request in enumerate(requests):
            if request.given_objects is None:  # the objects pass; in one pass it also writes "repeat -> table"
                edges = [] if request.options.max_relationships == 0 else [BinnedRelationship(subject=1, predicate="next to", object=2)]
                yield i, DecodeResult(decoded, [1.0] * 3, edges, [0.9] * len(edges), tokens=40, text="{}")
            else:  # the relationships pass reads the kept objects as positions 0 (chair) and 1 (table)
                second_prompts.append([(o.id, o.label) for o in request.given_objects])
                edge = BinnedRelationship(subject=1, predicate="next to", object=0)
                yield i, DecodeResult(list(request.given_objects), [1.0, 1.0], [edge], [0.8], tokens=9, text='],"relationships":[]}')

    monkeypatch.setattr(graph_writer, "decode", scripted_decode)
    cloud = random_room(0, n=300)
    joint = tiny_writer.generate(point_cloud=cloud, options={"relation_pass": "joint", "align_walls": False, "min_evidence": None})
    assert [o.id for o in joint.objects] == [0, 2] and not second_prompts
    assert [(r.subject, r.predicate, r.object) for r in joint.relationships] == [(0, "next to", 2)]
    events = list(tiny_writer.stream(point_cloud=cloud, options={"align_walls": False, "min_evidence": None}))
    separate = SceneGraph.model_validate(events[-1].data["graph"])
    assert second_prompts == [[(0, "chair"), (1, "table")]]
    assert [o.id for o in separate.objects] == [0, 2]
    assert [(r.subject, r.object, r.confidence) for r in separate.relationships] == [(2, 0, 0.8)]
    assert events[-1].data["tokens"] == 49 and "relate" in separate.timings_ms
    assert events[-1].data["text"] == '{}\n{"relationships":[]}'


def test_duplicates_are_merged_once_per_scene(tiny_writer, monkeypatch):
    """Each decoded object meets the merger once: the stream, the relationships pass and the graph
    share that one decision instead of merging the same objects again."""
    import graphwrit3r.model.graph_writer as graph_writer
    from graphwrit3r.model.generation.decoding import DecodeResult
    from graphwrit3r.model.generation.merging import DuplicateMerger
    from graphwrit3r.schemas import BinnedObject

    chair = BinnedObject(id=0, label="chair", center=(100, 100, 20), size=(20, 20, 36), yaw=0)
    table = BinnedObject(id=2, label="table", center=(160, 100, 16), size=(40, 24, 32), yaw=0)
    decoded = [chair, chair.model_copy(update={"id": 1}), table]

    def scripted_decode(llm, gtok, requests, **kwargs):
        for i, request in enumerate(requests):
            if request.given_objects is None:
                yield i, DecodeResult(decoded, [1.0] * 3, [], [], tokens=40, text="{}")
            else:
                yield i, DecodeResult(list(request.given_objects), [1.0, 1.0], [], [], tokens=9, text="]}")

    seen = []
    add = DuplicateMerger.add
    monkeypatch.setattr(DuplicateMerger, "add", lambda self, obj: seen.append(obj.id) or add(self, obj))
    monkeypatch.setattr(graph_writer, "decode", scripted_decode)
    graph = tiny_writer.generate(point_cloud=random_room(0, n=300), options={"align_walls": False, "min_evidence": None})
    assert [o.id for o in graph.objects] == [0, 2]
    assert seen == [0, 1, 2]
