"""Grounding scores travel in every export: GraphML attributes, GLB extras, the 3DSSG extra field."""

import io
import json
import struct

import networkx as nx

from graphwrit3r.schemas.convert import EXTRA_KEY, to_3dssg
from graphwrit3r.schemas.export import to_glb, to_graphml
from graphwrit3r.schemas.graph import Relationship, SceneGraph, SceneObject


def _grounded() -> SceneGraph:
    return SceneGraph(
        id="grounded",
        objects=[
            SceneObject(id=0, label="floor", center=(2, 2, 0), size=(4, 4, 0.05), yaw=0.0, evidence=0.97,
                        evidence_detail={"points": 5000.0, "surface": 0.95, "height": 1.0, "interior": 0.0}),
            SceneObject(id=1, label="chair", center=(1, 1, 0.45), size=(0.5, 0.5, 0.9), yaw=0.0, evidence=0.41),
            SceneObject(id=2, label="lamp", center=(3, 1, 0.8), size=(0.3, 0.3, 1.6), yaw=0.0),
        ],
        relationships=[
            Relationship(subject=1, predicate="standing on", object=0, consistency=0.88),
            Relationship(subject=2, predicate="same as", object=1),
        ],
    )


def test_graphml_carries_evidence_and_consistency():
    g = nx.read_graphml(io.StringIO(to_graphml(_grounded())))
    assert g.nodes["n0"]["evidence"] == 0.97 and g.nodes["n1"]["evidence"] == 0.41
    assert "evidence" not in g.nodes["n2"]
    edges = {d["predicate"]: d for _, _, d in g.edges(data=True)}
    assert edges["standing on"]["consistency"] == 0.88 and "consistency" not in edges["same as"]


def _glb_json(data: bytes) -> dict:
    length, kind = struct.unpack_from("<II", data, 12)
    assert kind == 0x4E4F534A  # "JSON"
    return json.loads(data[20 : 20 + length])


def _find(doc, key):
    if isinstance(doc, dict):
        if key in doc:
            yield doc
        for v in doc.values():
            yield from _find(v, key)
    elif isinstance(doc, list):
        for v in doc:
            yield from _find(v, key)


def test_glb_extras_carry_evidence_and_consistency():
    doc = _glb_json(to_glb(_grounded()))
    objects = {o["id"]: o for o in _find(doc, "evidence") if "label" in o}
    assert objects[0]["evidence"] == 0.97 and 2 not in objects  # unscored fields are left out, not null
    edges = [r for r in _find(doc, "consistency") if "predicate" in r]
    assert {(r["predicate"], r["consistency"]) for r in edges} == {("standing on", 0.88)}


def test_3dssg_objects_carry_evidence_as_an_extra_field():
    doc = to_3dssg(_grounded(), scan_id="s")
    by_id = {o["id"]: o for o in doc["objects"]["scans"][0]["objects"]}
    assert by_id["1"][EXTRA_KEY]["evidence"] == 0.41 and "evidence" not in by_id["2"].get(EXTRA_KEY, {})
