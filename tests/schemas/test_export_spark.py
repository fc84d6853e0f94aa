"""The Spark-DSG export loads in ``spark_dsg`` itself with every node, attribute and edge intact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graphwrit3r.schemas import Relationship, SceneGraph, SceneObject
from graphwrit3r.schemas.export_spark import to_spark_dsg_json
from graphwrit3r.schemas.vocab import object_classes_3dssg

spark_dsg = pytest.importorskip("spark_dsg")


def _graph() -> SceneGraph:
    return SceneGraph(
        id="room-7",
        objects=[
            SceneObject(id=3, label="chair", center=(1.0, 2.0, 0.45), size=(0.5, 0.6, 0.9), yaw=0.7, confidence=0.8),
            SceneObject(id=7, label="floor", center=(2.0, 2.5, 0.0), size=(4.0, 5.0, 0.05), yaw=0.0),
            SceneObject(id=2**40, label="reading nook", center=(-1.5, 0.25, 0.4), size=(1.2, 0.8, 0.8), yaw=-2.5),
        ],
        relationships=[
            Relationship(subject=3, predicate="standing on", object=7, confidence=0.9),
            Relationship(subject=7, predicate="supported by", object=3),  # same pair, other way: one Spark edge
            Relationship(subject=2**40, predicate="left", object=3),
        ],
    )


def _load(tmp_path, graph: SceneGraph):
    path = tmp_path / f"{graph.id}.sparkdsg.json"
    path.write_bytes(to_spark_dsg_json(graph))
    return spark_dsg.DynamicSceneGraph.load(str(path))


def test_spark_dsg_loads_nodes_with_their_attributes(tmp_path):
    graph = _graph()
    loaded = _load(tmp_path, graph)
    layer = loaded.get_layer(spark_dsg.DsgLayers.OBJECTS)
    nodes = {node.id.category_id: node for node in layer.nodes}
    assert sorted(nodes) == sorted(o.id for o in graph.objects) and loaded.num_nodes() == 3
    for obj in graph.objects:
        node = nodes[obj.id]
        attrs = node.attributes
        assert node.id.category == "O" and attrs.name == obj.label
        assert np.allclose(attrs.position, obj.center)
        box = attrs.bounding_box
        assert np.allclose(box.dimensions, obj.size, atol=1e-6) and np.allclose(box.world_P_center, obj.center)
        assert math.isclose(math.atan2(box.world_R_center[1, 0], box.world_R_center[0, 0]), obj.yaw, abs_tol=1e-6)
        assert attrs.metadata.get() == obj.model_dump(mode="json", exclude_none=True)
    assert nodes[3].attributes.semantic_label == object_classes_3dssg().index("chair")
    assert nodes[2**40].attributes.semantic_label == spark_dsg.ObjectNodeAttributes.NO_SEMANTIC_LABEL
    assert loaded.metadata.get()["scene_id"] == "room-7"


def test_spark_dsg_edges_carry_every_relationship_with_its_direction(tmp_path):
    graph = _graph()
    loaded = _load(tmp_path, graph)
    assert loaded.num_edges() == 2
    symbol = lambda i: spark_dsg.NodeSymbol("O", i).value  # noqa: E731
    found = []
    for edge in loaded.edges:
        assert {edge.source, edge.target} <= {symbol(o.id) for o in graph.objects}
        rels = edge.info.metadata.get()["relationships"]
        found += rels
        confidences = [r["confidence"] for r in rels if "confidence" in r]
        assert edge.info.weighted == bool(confidences)
        if confidences:
            assert math.isclose(edge.info.weight, max(confidences), rel_tol=1e-6)
    expected = [r.model_dump(mode="json", exclude_none=True) for r in graph.relationships]
    key = lambda r: (r["subject"], r["object"], r["predicate"])  # noqa: E731
    assert sorted(found, key=key) == sorted(expected, key=key)
    assert loaded.has_edge(symbol(3), symbol(7)) and loaded.has_edge(symbol(2**40), symbol(3))


def test_empty_graph_loads_as_an_empty_scene(tmp_path):
    loaded = _load(tmp_path, SceneGraph(id="empty"))
    assert loaded.num_nodes() == 0 and loaded.num_edges() == 0


def test_spark_dsg_rooms_layer_holds_the_rooms_and_their_objects(tmp_path):
    from graphwrit3r.schemas import Room

    graph = _graph().model_copy(update={"rooms": [
        Room(id=0, label="bedroom", polygon=[(0, 0), (4, 0), (4, 5), (0, 5)], objects=[3, 7]),
        Room(id=1, label="corridor", polygon=[(-3, 0), (0, 0), (0, 1.5), (-3, 1.5)], objects=[2**40]),
    ]})
    loaded = _load(tmp_path, graph)
    rooms = {node.id.category_id: node for node in loaded.get_layer(spark_dsg.DsgLayers.ROOMS).nodes}
    assert sorted(rooms) == [0, 1] and loaded.num_nodes() == 5
    bedroom = rooms[0]
    assert bedroom.id.category == "R" and bedroom.attributes.name == "bedroom"
    assert np.allclose(bedroom.attributes.position[:2], (2.0, 2.5))
    assert bedroom.attributes.metadata.get()["polygon"] == [[0, 0], [4, 0], [4, 5], [0, 5]]
    children = {room: sorted(spark_dsg.NodeSymbol(c).category_id for c in node.children()) for room, node in rooms.items()}
    assert children == {0: [3, 7], 1: [2**40]}
    for obj in graph.objects:
        parent = loaded.get_node(spark_dsg.NodeSymbol("O", obj.id)).get_parent()
        assert parent is not None and spark_dsg.NodeSymbol(parent).category == "R"
    plain = _load(tmp_path, _graph())  # without rooms: an empty rooms layer
    assert plain.num_nodes() == 3 and not list(plain.get_layer(spark_dsg.DsgLayers.ROOMS).nodes)
