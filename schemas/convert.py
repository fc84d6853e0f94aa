"""Convert scene graphs to and from the 3DSSG annotation layout and a Spark-DSG-style JSON.

3DSSG (Wald et al., CVPR 2020) ships two files; we read and write the same shapes::

    objects.json       {"scans": [{"scan": ID, "objects": [{"id": "1", "label": "chair",
                                    "obb": {"centroid": [x, y, z], "axesLengths": [dx, dy, dz],
                                            "normalizedAxes": [ax0x, ax0y, ax0z, ax1x, ..., ax2z]}}]}]}
    relationships.json {"scans": [{"scan": ID, "split": 0, "objects": {"1": "chair", ...},
                                    "relationships": [[subject, object, predicate_id, "predicate"], ...]}]}

* Box: the ``obb`` block is 3RScan's (``semseg.v2.json``) oriented box: full lengths along
  three unit axes, axis i = ``normalizedAxes[3i:3i+3]``. We write axis 0 = (cos yaw, sin yaw, 0),
  axis 1 = (-sin yaw, cos yaw, 0), axis 2 = +z. On reading, the axis closest to +z is taken as
  height and yaw comes from the first remaining axis (tilted boxes are projected to yaw-only).
  Official 3DSSG ``objects.json`` has no ``obb``; pass 3RScan's ``semseg.v2.json`` as
  ``semseg_json`` to take boxes from there.
* Ids: our object ids are written unchanged as 3DSSG ids (strings in objects.json, ints in
  relationships.json), so a round trip keeps them.
* Predicates: ``predicate_id`` is the index in :func:`vocab.predicates_3dssg` (0 = none).
  A predicate that is not one of the 27 after normalising case, ``_`` and spaces is mapped
  to the closest of them by string similarity (``difflib`` ratio >= ``closest_cutoff``, e.g.
  "standing_on", "build-in"); failing that it is kept as free text with id -1. On reading,
  id 0 / "none" entries are dropped (3DSSG lists no ``none`` edges; they are implicit).
* Sub-graph splits: 3DSSG ``relationships.json`` may hold several entries per scan, one per
  ``split`` (sub-graph). ``from_3dssg(..., split=k)`` reads one sub-graph (its ``objects``
  map restricts the objects); ``split=None`` merges every entry of the scan.
* Confidence, when present, travels as an extra ``confidence`` key / 5th relationship field.

Spark-DSG style (for robotics users; shaped like ``spark_dsg``'s JSON, not guaranteed to load
in it)::

    {"directed": true, "multigraph": true, "layer_ids": [2],
     "nodes": [{"id": 0, "layer": 2, "attributes": {"type": "ObjectNodeAttributes",
                "name": "chair", "semantic_label": 1, "position": [x, y, z],
                "bounding_box": {"type": "OBB", "dimensions": [dx, dy, dz],
                                 "world_P_center": [x, y, z], "world_R_center": 3x3 rows,
                                 "yaw": t, "min": [...], "max": [...]}, "confidence": c}}],
     "edges": [{"source": s, "target": o, "info": {"label": "standing on",
                "predicate_id": 15, "weight": 1.0, "weighted": false}}],
     "metadata": {"scene_id": ..., "frame": {"units": "m", "up": "+z"}}}

``min``/``max`` is the axis-aligned hull of the rotated box. ``semantic_label`` is the 3DSSG
class index or -1. Layer 2 is Spark-DSG's object layer.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from .errors import CodedError
from .graph import ModelInfo, Relationship, SceneGraph, SceneObject, wrap_yaw
from .vocab import object_classes_3dssg, predicates_3dssg

OBJECT_LAYER = 2
UNKNOWN_PREDICATE_ID = -1


class GraphConversionError(CodedError):
    """Input that cannot be converted. ``code`` is stable and machine-readable."""



def _norm(text: str) -> str:
    return " ".join(text.replace("_", " ").replace("-", " ").lower().split())


def predicate_id(predicate: str, closest_cutoff: float = 0.85) -> tuple[int, str]:
    """(3DSSG predicate id, canonical name) for free text; (-1, text) when nothing is close enough."""
    names = predicates_3dssg()
    keys = [_norm(n) for n in names]
    key = _norm(predicate)
    if key in keys:
        return keys.index(key), names[keys.index(key)]
    close = difflib.get_close_matches(key, keys, n=1, cutoff=closest_cutoff)
    if close:
        return keys.index(close[0]), names[keys.index(close[0])]
    return UNKNOWN_PREDICATE_ID, predicate


def _class_id(label: str) -> int:
    keys = [_norm(c) for c in object_classes_3dssg()]
    key = _norm(label)
    return keys.index(key) if key in keys else -1


def _axes(yaw: float) -> list[list[float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    return [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]


def to_3dssg(graph: SceneGraph, scan_id: str | None = None, closest_cutoff: float = 0.85) -> dict:
    """``{"objects": <objects.json>, "relationships": <relationships.json>}`` for one scan."""
    scan = scan_id or graph.id
    objects = []
    for obj in graph.objects:
        entry: dict[str, Any] = {
            "id": str(obj.id),
            "label": obj.label,
            "obb": {
                "centroid": list(obj.center),
                "axesLengths": list(obj.size),
                "normalizedAxes": [v for axis in _axes(obj.yaw) for v in axis],
            },
        }
        if obj.confidence is not None:
            entry["confidence"] = obj.confidence
        if obj.evidence is not None:
            entry["evidence"] = obj.evidence  # grounding (an extra field, as confidence is)
        objects.append(entry)
    relationships = []
    for rel in graph.relationships:
        pid, name = predicate_id(rel.predicate, closest_cutoff)
        row: list[Any] = [rel.subject, rel.object, pid, name]
        if rel.confidence is not None:
            row.append(rel.confidence)
        relationships.append(row)
    return {
        "objects": {"scans": [{"scan": scan, "objects": objects}]},
        "relationships": {
            "scans": [
                {
                    "scan": scan,
                    "split": 0,
                    "objects": {str(o.id): o.label for o in graph.objects},
                    "relationships": relationships,
                }
            ]
        },
    }


def _scan_entries(doc: Any, name: str) -> list[dict]:
    scans = doc.get("scans") if isinstance(doc, Mapping) else None
    if not isinstance(scans, list) or not all(isinstance(s, Mapping) for s in scans):
        raise GraphConversionError("3dssg_bad_layout", f'{name} must be {{"scans": [{{...}}, ...]}}')
    return scans


def scan_ids(objects_json: dict) -> list[str]:
    """The scan ids an objects.json holds, in file order."""
    return [str(s.get("scan")) for s in _scan_entries(objects_json, "objects.json")]


def relationship_splits(relationships_json: dict, scan_id: str) -> list[int | None]:
    """The sub-graph ``split`` values stored for one scan (None for an entry without one)."""
    return [
        s.get("split")
        for s in _scan_entries(relationships_json, "relationships.json")
        if str(s.get("scan")) == scan_id
    ]


def _obb_to_box(obb: Any, where: str) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
    try:
        center = tuple(float(v) for v in obb["centroid"])
        lengths = [float(v) for v in obb["axesLengths"]]
        flat = [float(v) for v in obb.get("normalizedAxes", [1, 0, 0, 0, 1, 0, 0, 0, 1])]
    except (KeyError, TypeError, ValueError) as exc:
        raise GraphConversionError("3dssg_bad_obb", f"{where}: obb needs centroid, axesLengths, normalizedAxes") from exc
    if len(center) != 3 or len(lengths) != 3 or len(flat) != 9:
        raise GraphConversionError("3dssg_bad_obb", f"{where}: obb vectors have the wrong length")
    axes = [flat[0:3], flat[3:6], flat[6:9]]
    up = max(range(3), key=lambda i: abs(axes[i][2]))
    first, second = [i for i in range(3) if i != up]
    yaw = wrap_yaw(math.atan2(axes[first][1], axes[first][0]))
    return center, (lengths[first], lengths[second], lengths[up]), yaw  # type: ignore[return-value]


def _semseg_obbs(semseg_json: Mapping | None) -> dict[str, Any]:
    if not semseg_json:
        return {}
    groups = semseg_json.get("segGroups", [])
    return {str(g.get("objectId", g.get("id"))): g.get("obb") for g in groups if isinstance(g, Mapping)}


def from_3dssg(
    objects_json: dict,
    relationships_json: dict,
    scan_id: str | None = None,
    *,
    split: int | None = None,
    semseg_json: dict | None = None,
) -> SceneGraph:
    """Read one scan (or one sub-graph ``split`` of it) from the 3DSSG layout into a SceneGraph."""
    object_scans = _scan_entries(objects_json, "objects.json")
    if scan_id is None:
        if len(object_scans) != 1:
            raise GraphConversionError(
                "3dssg_ambiguous_scan", f"objects.json holds {len(object_scans)} scans; pass scan_id"
            )
        scan_id = str(object_scans[0].get("scan"))
    scan_objects = [s for s in object_scans if str(s.get("scan")) == scan_id]
    if not scan_objects:
        raise GraphConversionError("3dssg_unknown_scan", f"scan {scan_id!r} is not in objects.json")
    rel_entries = [
        s
        for s in _scan_entries(relationships_json, "relationships.json")
        if str(s.get("scan")) == scan_id and (split is None or s.get("split") == split)
    ]
    if split is not None and not rel_entries:
        raise GraphConversionError("3dssg_unknown_split", f"scan {scan_id!r} has no split {split}")

    keep: set[str] | None = None
    if split is not None:
        keep = set()
        for entry in rel_entries:  # the split's object map, else the objects its edges name
            listed = entry.get("objects") or {str(v) for row in entry.get("relationships", []) for v in row[:2]}
            keep.update(str(k) for k in listed)
    obbs = _semseg_obbs(semseg_json)
    objects: list[SceneObject] = []
    for raw in scan_objects[0].get("objects", []):
        oid = str(raw.get("id")) if isinstance(raw, Mapping) else ""
        if not oid.isdigit():
            raise GraphConversionError("3dssg_bad_object", f"object id {oid!r} must be a non-negative integer")
        if keep is not None and oid not in keep:
            continue
        obb = raw.get("obb") or obbs.get(oid)
        if obb is None:
            raise GraphConversionError("3dssg_missing_obb", f"object {oid} has no obb (pass semseg_json?)")
        center, size, yaw = _obb_to_box(obb, f"object {oid}")
        try:
            objects.append(
                SceneObject(
                    id=int(oid),
                    label=str(raw.get("label", "")),
                    center=center,
                    size=size,
                    yaw=yaw,
                    confidence=raw.get("confidence"),
                )
            )
        except (ValidationError, ValueError) as exc:
            raise GraphConversionError("3dssg_bad_object", f"object {oid}: {exc}") from exc

    known = {o.id for o in objects}
    relationships: list[Relationship] = []
    seen: set[tuple[int, int, str]] = set()
    names = predicates_3dssg()
    for entry in rel_entries:
        for row in entry.get("relationships", []):
            if not isinstance(row, list | tuple) or len(row) < 3:
                raise GraphConversionError("3dssg_bad_relationship", f"relationship {row!r} is not [s, o, id, name]")
            try:
                subject, obj, pid = int(row[0]), int(row[1]), int(row[2])
            except (TypeError, ValueError) as exc:
                raise GraphConversionError("3dssg_bad_relationship", f"relationship {row!r}: ids must be ints") from exc
            name = str(row[3]) if len(row) > 3 else (names[pid] if 0 <= pid < len(names) else "")
            if pid == 0 or _norm(name) == "none" or subject not in known or obj not in known or subject == obj:
                continue
            if (subject, obj, name) in seen:
                continue
            seen.add((subject, obj, name))
            confidence = row[4] if len(row) > 4 else None
            try:
                relationships.append(Relationship(subject=subject, predicate=name, object=obj, confidence=confidence))
            except (ValidationError, ValueError) as exc:
                raise GraphConversionError("3dssg_bad_relationship", f"relationship {row!r}: {exc}") from exc
    graph_id = scan_id if split is None else f"{scan_id}_{split}"
    return SceneGraph(id=graph_id[:128], model=ModelInfo(name="3dssg"), objects=objects, relationships=relationships)


def _aabb(obj: SceneObject) -> tuple[list[float], list[float]]:
    c, s = abs(math.cos(obj.yaw)), abs(math.sin(obj.yaw))
    half = (
        (c * obj.size[0] + s * obj.size[1]) / 2,
        (s * obj.size[0] + c * obj.size[1]) / 2,
        obj.size[2] / 2,
    )
    return [obj.center[i] - half[i] for i in range(3)], [obj.center[i] + half[i] for i in range(3)]


def to_spark_dsg(graph: SceneGraph) -> dict:
    """A Spark-DSG-style JSON (object layer only); see the module docstring for the layout."""
    nodes = []
    for obj in graph.objects:
        lo, hi = _aabb(obj)
        attributes: dict[str, Any] = {
            "type": "ObjectNodeAttributes",
            "name": obj.label,
            "semantic_label": _class_id(obj.label),
            "position": list(obj.center),
            "bounding_box": {
                "type": "OBB",
                "dimensions": list(obj.size),
                "world_P_center": list(obj.center),
                "world_R_center": [list(r) for r in zip(*_axes(obj.yaw), strict=True)],
                "yaw": obj.yaw,
                "min": lo,
                "max": hi,
            },
        }
        if obj.confidence is not None:
            attributes["confidence"] = obj.confidence
        nodes.append({"id": obj.id, "layer": OBJECT_LAYER, "attributes": attributes})
    edges = []
    for rel in graph.relationships:
        pid, _ = predicate_id(rel.predicate)
        info: dict[str, Any] = {"label": rel.predicate, "predicate_id": pid, "weighted": False, "weight": 1.0}
        if rel.confidence is not None:
            info.update(weighted=True, weight=rel.confidence)
        edges.append({"source": rel.subject, "target": rel.object, "info": info})
    return {
        "directed": True,
        "multigraph": True,
        "layer_ids": [OBJECT_LAYER],
        "nodes": nodes,
        "edges": edges,
        "metadata": {
            "scene_id": graph.id,
            "model": graph.model.model_dump(),
            "frame": graph.frame.model_dump(),
        },
    }


def from_spark_dsg(doc: dict) -> SceneGraph:
    """Read the layout :func:`to_spark_dsg` writes (object-layer nodes only) back into a SceneGraph."""
    if not isinstance(doc, Mapping) or not isinstance(doc.get("nodes"), list):
        raise GraphConversionError("spark_dsg_bad_layout", 'expected {"nodes": [...], "edges": [...]}')
    try:
        objects = []
        for node in doc["nodes"]:
            if node.get("layer", OBJECT_LAYER) != OBJECT_LAYER:
                continue
            attrs = node["attributes"]
            box = attrs["bounding_box"]
            objects.append(
                SceneObject(
                    id=int(node["id"]),
                    label=attrs["name"],
                    center=tuple(box.get("world_P_center", attrs.get("position"))),
                    size=tuple(box["dimensions"]),
                    yaw=wrap_yaw(float(box.get("yaw", 0.0))),
                    confidence=attrs.get("confidence"),
                )
            )
        known = {o.id for o in objects}
        relationships = []
        for edge in doc.get("edges", []):
            info = edge.get("info", {})
            if edge["source"] not in known or edge["target"] not in known:
                continue
            relationships.append(
                Relationship(
                    subject=int(edge["source"]),
                    object=int(edge["target"]),
                    predicate=info["label"],
                    confidence=info.get("weight") if info.get("weighted") else None,
                )
            )
        meta = doc.get("metadata", {})
        return SceneGraph(
            id=str(meta.get("scene_id") or "spark_dsg"),
            model=ModelInfo(**meta["model"]) if "model" in meta else ModelInfo(),
            objects=objects,
            relationships=relationships,
        )
    except (KeyError, TypeError, ValueError) as exc:  # pydantic's ValidationError is a ValueError
        raise GraphConversionError("spark_dsg_bad_node", f"cannot read node or edge: {exc}") from exc
