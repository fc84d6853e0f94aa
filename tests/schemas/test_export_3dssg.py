"""The 3DSSG export reads with the field accesses of the 3DSSG / 3RScan data loaders."""

from __future__ import annotations

import json

from graphwrit3r.schemas import Relationship, SceneGraph, SceneObject
from graphwrit3r.schemas.convert import from_3dssg, to_3dssg
from graphwrit3r.schemas.ssg_classes import class_ids, class_mapping
from graphwrit3r.schemas.vocab import object_classes_3dssg, predicates_3dssg

NYU40_TO_EIGEN13 = {1: 12, 2: 5, 3: 6, 4: 1, 5: 4, 6: 9, 7: 10, 8: 12, 9: 13, 10: 6, 11: 8, 12: 6, 13: 13, 14: 10,
                    15: 6, 16: 13, 17: 6, 18: 7, 19: 7, 20: 5, 21: 7, 22: 3, 23: 2, 24: 6, 25: 11, 26: 7, 27: 7,
                    28: 7, 29: 7, 30: 7, 31: 7, 32: 6, 33: 7, 34: 7, 35: 7, 36: 7, 37: 7, 38: 7, 39: 6, 40: 7}


def read_like_3dssg(objects_json: dict, relationships_json: dict) -> dict:
    """What the benchmark's loaders do with the two files: str ids cast to int, 4-field relationship rows."""
    scans = {}
    for scan in objects_json["scans"]:
        objects = {}
        for obj in scan["objects"]:
            objects[int(obj["id"])] = {
                "global_id": int(obj["global_id"]), "label": obj["label"], "nyu40": int(obj["nyu40"]),
                "eigen13": int(obj["eigen13"]), "rio27": int(obj["rio27"]),
                "color": int(obj["ply_color"].lstrip("#"), 16), "attributes": dict(obj["attributes"]),
                "affordances": list(obj["affordances"]),
            }
        scans[scan["scan"]] = {"objects": objects, "edges": []}
    for scan in relationships_json["scans"]:
        names = scan["objects"]
        for rel in scan["relationships"]:
            subject, obj, predicate_id, predicate = rel
            assert names[str(subject)] and names[str(obj)]
            scans[scan["scan"]]["edges"].append((int(subject), int(obj), int(predicate_id), predicate))
        assert isinstance(scan["split"], int)
    return scans


def _graph() -> SceneGraph:
    return SceneGraph(
        id="scan-9",
        objects=[
            SceneObject(id=1, label="floor", center=(2.0, 2.0, 0.0), size=(4.0, 4.0, 0.05), yaw=0.0),
            SceneObject(id=4, label="Armchair", center=(1.0, 1.5, 0.45), size=(0.5, 0.55, 0.9), yaw=2.7,
                        confidence=0.8),
            SceneObject(id=5, label="reading nook", center=(2.0, 1.0, 0.4), size=(1.2, 0.8, 0.8), yaw=-1.0),
        ],
        relationships=[
            Relationship(subject=4, predicate="standing on", object=1, confidence=0.6),
            Relationship(subject=5, predicate="next to", object=4),
        ],
    )


def test_export_reads_with_the_benchmark_field_accesses():
    doc = json.loads(json.dumps(to_3dssg(_graph())))
    scans = read_like_3dssg(doc["objects"], doc["relationships"])
    objects = scans["scan-9"]["objects"]
    assert objects[4]["label"] == "Armchair" and objects[4]["nyu40"] == 5 and objects[4]["rio27"] == 5
    assert objects[4]["eigen13"] == 4 and objects[4]["global_id"] == object_classes_3dssg().index("armchair") + 1
    assert objects[1]["nyu40"] == 2 and objects[1]["eigen13"] == 5 and objects[1]["rio27"] == 2
    assert (objects[5]["global_id"], objects[5]["nyu40"], objects[5]["rio27"]) == (0, 0, 0)  # not a 3DSSG class
    assert len({o["color"] for o in objects.values()}) == 3
    names = predicates_3dssg()
    assert scans["scan-9"]["edges"] == [(4, 1, names.index("standing on"), "standing on"), (5, 4, -1, "next to")]


def test_confidences_travel_in_an_extra_field_and_read_back():
    graph = _graph()
    doc = to_3dssg(graph)
    chair = doc["objects"]["scans"][0]["objects"][1]
    assert chair["graphwrit3r"] == {"confidence": 0.8} and "graphwrit3r" not in doc["objects"]["scans"][0]["objects"][0]
    assert doc["relationships"]["scans"][0]["graphwrit3r"] == [{"confidence": 0.6}, {}]
    back = from_3dssg(doc["objects"], doc["relationships"])
    assert [o.confidence for o in back.objects] == [None, 0.8, None]
    assert [r.confidence for r in back.relationships] == [0.6, None]


def test_the_mapping_covers_every_class_with_ids_in_range():
    mapping = class_mapping()
    assert set(mapping) == set(object_classes_3dssg())
    for label, ids in mapping.items():
        assert 1 <= ids.nyu40 <= 40 and 1 <= ids.rio27 <= 27, label
        assert ids.eigen13 == NYU40_TO_EIGEN13[ids.nyu40], label
    assert class_ids("Kitchen_Cabinet") == mapping["kitchen cabinet"]
    assert sorted(i.global_id for i in mapping.values()) == list(range(1, 161))
