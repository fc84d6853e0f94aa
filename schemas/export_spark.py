"""Spark-DSG export written through the ``spark_dsg`` package itself, so ``DynamicSceneGraph.load`` reads it.

Layout (MIT-SPARK's Hydra conventions): every object is a node of the ``OBJECTS`` layer with symbol
``O(<object id>)`` and :class:`spark_dsg.ObjectNodeAttributes`: ``name`` = label, ``semantic_label`` =
3DSSG class index (``NO_SEMANTIC_LABEL`` when the label is not one of the 160), ``position`` = box
centre, ``bounding_box`` = an OBB (``dimensions`` = size, ``world_R_center`` = the yaw about +z),
``color`` = the label's export colour, and ``metadata`` = every schema field of the object
(``id``, ``label``, ``yaw``, ``confidence`` and any optional field such as ``evidence``).

Spark-DSG edges are undirected and there is at most one per node pair, so all relationships between
two objects share one edge whose ``metadata["relationships"]`` lists them with their direction;
``weight`` is the highest confidence among them (``weighted`` when any has one). The graph metadata
holds the scene id, model, frame and creation time. Coordinates stay z-up metres, as in Spark-DSG.

A graph with a ``rooms`` layer (a partitioned scan) also fills Spark-DSG's ``ROOMS`` layer: one node
``R(<room id>)`` per room with :class:`spark_dsg.RoomNodeAttributes` (``name`` = label, ``position`` =
the outline's centroid at floor height, ``bounding_box`` = the outline's axis-aligned bounds, and
``metadata`` = the room's schema fields, polygon included), and an interlayer edge room -> object
for each object it contains (Spark-DSG's parent/child containment, as Hydra builds it).

``spark_dsg`` is an optional dependency (``pip install graphwrit3r[spark]``): it pulls in pandas,
matplotlib and seaborn, which a server does not otherwise need.
"""

from __future__ import annotations

import math
import tempfile
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from .graph import SceneGraph
from .vocab import object_classes_3dssg

OBJECT_CATEGORY = "O"
ROOM_CATEGORY = "R"
SPARK_DSG_MEDIA_TYPE = "application/json"


class SparkDsgUnavailable(ImportError):
    """``spark_dsg`` is not installed; the message says how to get it."""


def _spark() -> Any:
    try:
        import spark_dsg
    except ImportError as exc:
        raise SparkDsgUnavailable(
            "the Spark-DSG export needs the spark_dsg package: pip install 'graphwrit3r[spark]'"
        ) from exc
    return spark_dsg


def _class_index(label: str) -> int | None:
    key = label.strip().lower()
    classes = object_classes_3dssg()
    return classes.index(key) if key in classes else None


def _yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=np.float32)


def build_spark_dsg(graph: SceneGraph) -> Any:
    """The graph as a ``spark_dsg.DynamicSceneGraph`` (objects, and rooms when the graph has them)."""
    from .export import label_color  # GLB and Spark-DSG share one colour per label

    dsg = _spark()
    scene = dsg.DynamicSceneGraph()
    for obj in graph.objects:
        attrs = dsg.ObjectNodeAttributes()
        attrs.name = obj.label
        index = _class_index(obj.label)
        if index is not None:
            attrs.semantic_label = index
        attrs.position = np.asarray(obj.center, dtype=np.float64)
        center = np.asarray(obj.center, dtype=np.float32)
        attrs.bounding_box = dsg.BoundingBox(dsg.BoundingBoxType.OBB, np.asarray(obj.size, dtype=np.float32),
                                             center, _yaw_rotation(obj.yaw))
        attrs.color = np.asarray(label_color(obj.label)[:3], dtype=np.uint8)
        attrs.metadata.set(obj.model_dump(mode="json", exclude_none=True))
        scene.add_node(dsg.DsgLayers.OBJECTS, dsg.NodeSymbol(OBJECT_CATEGORY, obj.id), attrs)
    pairs: dict[tuple[int, int], list[dict[str, Any]]] = defaultdict(list)
    for rel in graph.relationships:
        pairs[(min(rel.subject, rel.object), max(rel.subject, rel.object))].append(
            rel.model_dump(mode="json", exclude_none=True))
    for rels in pairs.values():
        edge = dsg.EdgeAttributes()
        confidences = [r["confidence"] for r in rels if "confidence" in r]
        edge.weighted = bool(confidences)
        edge.weight = max(confidences) if confidences else 1.0
        edge.metadata.set({"relationships": rels})
        first = rels[0]
        scene.insert_edge(dsg.NodeSymbol(OBJECT_CATEGORY, first["subject"]),
                          dsg.NodeSymbol(OBJECT_CATEGORY, first["object"]), edge)
    _add_rooms(dsg, scene, graph)
    scene.metadata.set({
        "scene_id": graph.id,
        "created_at": graph.created_at.isoformat(),
        "model": graph.model.model_dump(mode="json"),
        "frame": graph.frame.model_dump(mode="json"),
    })
    return scene


def _add_rooms(dsg: Any, scene: Any, graph: SceneGraph) -> None:
    """The ROOMS layer and its room -> object containment edges (nothing for a one-room graph)."""
    z = [o.center[2] - o.size[2] / 2 for o in graph.objects]
    floor = float(min(z)) if z else 0.0
    for room in graph.rooms:
        poly = np.asarray(room.polygon, dtype=np.float64)
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        attrs = dsg.RoomNodeAttributes()
        attrs.name = room.label
        attrs.position = np.array([*poly.mean(axis=0), floor], dtype=np.float64)
        centre = np.array([*((lo + hi) / 2), floor], dtype=np.float32)
        size = np.array([*np.maximum(hi - lo, 1e-3), 1e-3], dtype=np.float32)
        attrs.bounding_box = dsg.BoundingBox(dsg.BoundingBoxType.AABB, size, centre, np.eye(3, dtype=np.float32))
        attrs.metadata.set(room.model_dump(mode="json"))
        symbol = dsg.NodeSymbol(ROOM_CATEGORY, room.id)
        scene.add_node(dsg.DsgLayers.ROOMS, symbol, attrs)
        for obj_id in room.objects:
            scene.insert_edge(symbol, dsg.NodeSymbol(OBJECT_CATEGORY, obj_id))


def to_spark_dsg_json(graph: SceneGraph) -> bytes:
    """The file ``spark_dsg`` writes for :func:`build_spark_dsg` (JSON; ``DynamicSceneGraph.load`` reads it)."""
    scene = build_spark_dsg(graph)
    with tempfile.TemporaryDirectory(prefix="graphwrit3r-spark-") as folder:
        path = Path(folder) / "scene.json"
        scene.save(str(path), include_mesh=False)
        return path.read_bytes()
