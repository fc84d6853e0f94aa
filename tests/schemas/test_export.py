"""GraphML and GLB exports: they open in standard tools and put every object where it belongs."""

from __future__ import annotations

import io
import json
import math
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graphwrit3r.schemas import Relationship, SceneGraph, SceneObject
from graphwrit3r.schemas.export import (
    GRAPHML_NS,
    OUTLINE_SUFFIX,
    RELATIONSHIPS_NODE,
    ZUP_TO_YUP,
    extents_yup,
    glb_node_name,
    object_node_matrix_yup,
    object_transform_yup,
    relationship_node_name,
    to_glb,
    to_graphml,
    xml_safe,
    yaw_rotation_yup,
    zup_to_yup,
)

trimesh = pytest.importorskip("trimesh")


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _corners_zup(obj: SceneObject) -> np.ndarray:
    """The eight box corners computed straight from the z-up schema fields."""
    half = np.array(obj.size) / 2.0
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return (signs * half) @ _rz(obj.yaw).T + np.array(obj.center)


def _sample_graph() -> SceneGraph:
    return SceneGraph(
        objects=[
            SceneObject(id=3, label="chair", center=(1.0, 2.0, 0.45), size=(0.5, 0.6, 0.9), yaw=0.7),
            SceneObject(id=7, label="floor", center=(2.0, 2.5, 0.0), size=(4.0, 5.0, 0.05), yaw=0.0),
            SceneObject(id=9, label="table", center=(-1.5, 0.25, 0.4), size=(1.2, 0.8, 0.8), yaw=-2.5, confidence=0.8),
        ],
        relationships=[
            Relationship(subject=3, predicate="standing on", object=7),
            Relationship(subject=9, predicate="standing on", object=7, confidence=0.9),
            Relationship(subject=3, predicate="close by", object=9),
            Relationship(subject=3, predicate="left", object=9),  # parallel edge, same pair
        ],
    )


def _glb_json(data: bytes) -> dict:
    magic, version, total = struct.unpack("<4sII", data[:12])
    assert (magic, version, total) == (b"glTF", 2, len(data))
    length, kind = struct.unpack("<I4s", data[12:20])
    assert kind == b"JSON"
    return json.loads(data[20 : 20 + length])


# ------------------------------------------------------------------ frame conversion


def test_zup_to_yup_is_the_documented_map() -> None:
    assert zup_to_yup((1.0, 2.0, 3.0)).tolist() == [1.0, 3.0, -2.0]
    assert np.isclose(np.linalg.det(ZUP_TO_YUP), 1.0)  # a rotation: handedness kept
    up = zup_to_yup((0.0, 0.0, 1.0))
    assert up.tolist() == [0.0, 1.0, 0.0]  # z-up becomes y-up


@given(st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False))
@settings(max_examples=50, deadline=None)
def test_yaw_about_z_becomes_same_angle_about_y(yaw: float) -> None:
    conjugated = ZUP_TO_YUP @ _rz(yaw) @ ZUP_TO_YUP.T
    assert np.allclose(conjugated, yaw_rotation_yup(yaw), atol=1e-12)
    # the y axis (up) is fixed by the rotation
    assert np.allclose(yaw_rotation_yup(yaw) @ np.array([0.0, 1.0, 0.0]), [0.0, 1.0, 0.0])


@given(
    center=st.tuples(*[st.floats(-30, 30, allow_nan=False)] * 3),
    size=st.tuples(*[st.floats(0.01, 10, allow_nan=False)] * 3),
    yaw=st.floats(min_value=-3.14159, max_value=math.pi, allow_nan=False),
)
@settings(max_examples=50, deadline=None)
def test_node_transform_moves_box_corners_like_the_point_map(center, size, yaw) -> None:
    obj = SceneObject(id=0, label="x", center=center, size=size, yaw=yaw)
    half = np.array(extents_yup(obj)) / 2.0
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    local = np.c_[signs * half, np.ones(8)]
    placed = (local @ object_transform_yup(obj).T)[:, :3]
    expected = zup_to_yup(_corners_zup(obj))
    # same set of corners (order differs because the axes are permuted)
    assert np.allclose(np.sort(placed.round(6), axis=0), np.sort(expected.round(6), axis=0), atol=1e-5)


# ------------------------------------------------------------------ GLB


def test_glb_opens_in_trimesh_with_one_node_per_object_at_its_position() -> None:
    graph = _sample_graph()
    scene = trimesh.load(io.BytesIO(to_glb(graph)), file_type="glb")
    by_name = {name: scene.graph.get(name) for name in scene.graph.nodes_geometry}
    objects = graph.object_by_id()
    edges = {relationship_node_name(i, r, objects) for i, r in enumerate(graph.relationships)}
    assert set(by_name) == {glb_node_name(o) for o in graph.objects} | edges | {"floor #7" + OUTLINE_SUFFIX}
    for obj in graph.objects:
        matrix, geom_name = by_name[glb_node_name(obj)]
        x, y, z = obj.center
        assert np.allclose(matrix[:3, 3], [x, z, -y], atol=1e-6)
        assert np.allclose(matrix, object_node_matrix_yup(obj), atol=1e-6)
        mesh = scene.geometry[geom_name]
        assert mesh.metadata["label"] == obj.label
        # the placed box's corners are exactly the schema box's corners, mapped to y-up
        world = trimesh.transform_points(mesh.vertices, matrix)
        expected = zup_to_yup(_corners_zup(obj))
        assert np.allclose(np.sort(world.round(5), axis=0), np.sort(expected.round(5), axis=0), atol=1e-4)
    assert by_name["chair #3"][1] != by_name["floor #7"][1]  # one mesh (colour) per label
    extras = scene.metadata
    assert [o["node"] for o in extras["objects"]] == [glb_node_name(o) for o in graph.objects]
    assert extras["objects"][2]["confidence"] == 0.8 and extras["objects"][0]["center_zup"] == [1.0, 2.0, 0.45]


def test_glb_objects_with_one_label_share_a_mesh() -> None:
    objects = [SceneObject(id=i, label="chair", center=(i, 0, 0.4), size=(0.5, 0.5, 0.8), yaw=0.1 * i) for i in range(5)]
    data = to_glb(SceneGraph(objects=objects))
    doc = _glb_json(data)
    assert len(doc["meshes"]) == 1 and len([n for n in doc["nodes"] if "mesh" in n]) == 5


def test_glb_relationship_lines_join_subject_and_object_centres() -> None:
    graph = _sample_graph()
    data = to_glb(graph)
    scene = trimesh.load(io.BytesIO(data), file_type="glb")
    centers = {o.id: zup_to_yup(o.center) for o in graph.objects}
    objects = graph.object_by_id()
    for index, rel in enumerate(graph.relationships):
        name = relationship_node_name(index, rel, objects)
        assert scene.graph.transforms.parents[name] == RELATIONSHIPS_NODE
        matrix, geom_name = scene.graph.get(name)
        segment = trimesh.transform_points(scene.geometry[geom_name].vertices, matrix)
        assert np.allclose(segment, [centers[rel.subject], centers[rel.object]], atol=1e-5)
    doc = _glb_json(data)
    line_meshes = [m for m in doc["meshes"] if m["primitives"][0].get("mode") == 1]  # glTF LINES
    assert len(line_meshes) == len(graph.relationships) + 1  # one per edge, one outline for the floor
    extras = doc["scenes"][0]["extras"]
    assert extras["graph_id"] == graph.id
    assert [(r["subject"], r["predicate"], r["object"]) for r in extras["relationships"]] == [
        (r.subject, r.predicate, r.object) for r in graph.relationships
    ]
    assert all(r["drawn"] for r in extras["relationships"])


def test_glb_nodes_carry_their_fields_as_extras() -> None:
    graph = _sample_graph()
    doc = _glb_json(to_glb(graph))
    nodes = {n["name"]: n for n in doc["nodes"]}
    for obj in graph.objects:
        assert nodes[glb_node_name(obj)]["extras"] == obj.model_dump(mode="json", exclude_none=True)
    assert nodes["table #9"]["extras"]["confidence"] == 0.8
    objects = graph.object_by_id()
    for index, rel in enumerate(graph.relationships):
        assert nodes[relationship_node_name(index, rel, objects)]["extras"] == rel.model_dump(mode="json",
                                                                                                exclude_none=True)


def test_glb_materials_are_translucent_and_the_shell_is_nearly_clear_with_outlines() -> None:
    graph = _sample_graph()
    doc = _glb_json(to_glb(graph))
    nodes = {n["name"]: n for n in doc["nodes"]}
    def material(node_name: str) -> dict:
        mesh = doc["meshes"][nodes[node_name]["mesh"]]
        return doc["materials"][mesh["primitives"][0]["material"]]
    chair, floor = material("chair #3"), material("floor #7")
    assert chair["alphaMode"] == floor["alphaMode"] == "BLEND"
    assert 0.3 < chair["pbrMetallicRoughness"]["baseColorFactor"][3] < 0.9
    assert floor["pbrMetallicRoughness"]["baseColorFactor"][3] <= 0.1
    assert chair["pbrMetallicRoughness"]["baseColorFactor"][:3] != floor["pbrMetallicRoughness"]["baseColorFactor"][:3]
    outline = nodes["floor #7" + OUTLINE_SUFFIX]
    assert doc["nodes"].index(outline) in nodes["floor #7"]["children"]
    positions = doc["accessors"][doc["meshes"][outline["mesh"]]["primitives"][0]["attributes"]["POSITION"]]
    assert positions["count"] == 24 and doc["meshes"][outline["mesh"]]["primitives"][0]["mode"] == 1  # 12 edges
    assert "chair #3" + OUTLINE_SUFFIX not in nodes


def test_glb_without_edges_and_with_coincident_centres() -> None:
    graph = SceneGraph(
        objects=[
            SceneObject(id=0, label="cup", center=(1, 1, 1), size=(0.1, 0.1, 0.1), yaw=0.0),
            SceneObject(id=1, label="saucer", center=(1, 1, 1), size=(0.2, 0.2, 0.02), yaw=0.0),
        ],
        relationships=[Relationship(subject=0, predicate="standing on", object=1)],
    )
    scene = trimesh.load(io.BytesIO(to_glb(graph)), file_type="glb")
    assert sorted(scene.graph.nodes_geometry) == ["cup #0", "saucer #1"]  # zero-length edge not drawn
    assert RELATIONSHIPS_NODE not in scene.graph.nodes
    assert scene.metadata["relationships"][0]["drawn"] is False
    scene = trimesh.load(io.BytesIO(to_glb(_sample_graph(), include_edges=False)), file_type="glb")
    assert RELATIONSHIPS_NODE not in scene.graph.nodes


def test_empty_graph_is_a_valid_glb() -> None:
    graph = SceneGraph()
    data = to_glb(graph)
    doc = _glb_json(data)
    assert doc["asset"]["version"] == "2.0"
    assert doc["scenes"][0]["nodes"] == []
    scene = trimesh.load(io.BytesIO(data), file_type="glb")
    assert len(scene.geometry) == 0
    assert scene.metadata["graph_id"] == graph.id


# ------------------------------------------------------------------ GraphML


def _graphml_tree(text: str) -> ET.Element:
    return ET.fromstring(text.encode("utf-8"))


def test_graphml_holds_every_object_and_relationship() -> None:
    graph = _sample_graph()
    root = _graphml_tree(to_graphml(graph))
    ns = {"g": GRAPHML_NS}
    body = root.find("g:graph", ns)
    assert body is not None and body.get("edgedefault") == "directed"
    nodes = body.findall("g:node", ns)
    edges = body.findall("g:edge", ns)
    assert len(nodes) == len(graph.objects)
    assert len(edges) == len(graph.relationships)
    assert len({e.get("id") for e in edges}) == len(edges)
    assert [(e.get("source"), e.get("target")) for e in edges][-2:] == [("n3", "n9"), ("n3", "n9")]


def test_graphml_reads_back_in_networkx_with_attributes() -> None:
    nx = pytest.importorskip("networkx")
    graph = _sample_graph()
    g = nx.read_graphml(io.BytesIO(to_graphml(graph).encode("utf-8")))
    assert g.is_directed() and g.is_multigraph()  # the parallel edge survives
    assert g.graph["id"] == graph.id
    for obj in graph.objects:
        node = g.nodes[f"n{obj.id}"]
        assert node["label"] == obj.label
        assert node["object_id"] == obj.id
        assert (node["center_x"], node["center_y"], node["center_z"]) == pytest.approx(obj.center)
        assert (node["size_x"], node["size_y"], node["size_z"]) == pytest.approx(obj.size)
        assert node["yaw"] == pytest.approx(obj.yaw)
    predicates = sorted(d["predicate"] for _, _, d in g.edges(data=True))
    assert predicates == sorted(r.predicate for r in graph.relationships)
    assert g.nodes["n9"]["confidence"] == pytest.approx(0.8)
    assert "confidence" not in g.nodes["n3"]


@given(st.text(min_size=1, max_size=64).filter(lambda s: s.strip()))
@settings(max_examples=60, deadline=None)
def test_graphml_any_label_stays_well_formed(label: str) -> None:
    graph = SceneGraph(
        id=f"g\t\n\r<&>\"'{label[:50]}",
        objects=[
            SceneObject(id=0, label=label, center=(0, 0, 0), size=(1, 1, 1), yaw=0.0),
            SceneObject(id=1, label="wall", center=(1, 0, 0), size=(1, 1, 1), yaw=0.0),
        ],
        relationships=[Relationship(subject=0, predicate=label, object=1)],
    )
    root = _graphml_tree(to_graphml(graph))
    texts = [d.text for d in root.iter(f"{{{GRAPHML_NS}}}data") if d.get("key") == "n_label"]
    assert len(texts) == 2
    # labels round-trip exactly, except characters XML cannot carry, which become U+FFFD
    assert texts[0] == xml_safe(label) and texts[1] == "wall"
    body = root.find(f"{{{GRAPHML_NS}}}graph")
    assert body is not None and body.get("id") == xml_safe(graph.id)  # the awkward graph id survives as an attribute
