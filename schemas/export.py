"""Scene-graph exports for tools outside GraphWrit3R: GraphML (graph tools) and GLB (3D engines).

3DSSG and Spark-DSG JSON live in ``schemas/convert.py``; this module holds the two formats that
are not JSON dialects of our own schema.

Coordinate frames
-----------------
A :class:`~graphwrit3r.schemas.graph.SceneGraph` is z-up, metres, yaw in radians about +z.
glTF (and so GLB, Unity, ARKit, three.js) is y-up, metres, right-handed. The GLB export maps
points with the proper rotation (-90 degrees about +x)::

    (x, y, z)  ->  (x, z, -y)

A yaw ``θ`` about +z becomes the same angle ``θ`` about +y: the z-up rotation ``Rz(θ)`` conjugated
by that map is exactly ``Ry(θ)``, so a box's local +x axis ``(cos θ, sin θ, 0)`` lands on
``(cos θ, 0, -sin θ)``, which is where ``Ry(θ)`` sends +x. Box extents ``(dx, dy, dz)`` along
the object's own axes become ``(dx, dz, dy)`` along its y-up axes. GraphML keeps the graph's
own z-up frame (it is not a 3D format), and says so in a graph attribute.

GLB layout: one node per object named ``"<label> #<id>"`` (``extras`` = the object's fields) whose
matrix is ``T(centre) · Ry(yaw) · S(extents)`` over a unit box mesh shared by all objects with that
label, in a translucent material of the label's colour; walls, floor and ceiling nearly clear with
outlined edges; one line node per drawable relationship (``extras`` = its fields) under a
``relationships`` node; the scene ``extras`` carry the graph id, this frame note and every
object's and relationship's schema fields.
"""

from __future__ import annotations

import colorsys
import hashlib
import json
import math
import re
import struct
from dataclasses import dataclass

import numpy as np

from .graph import Relationship, SceneGraph, SceneObject

# z-up -> y-up: a proper rotation (det = +1), so handedness is kept.
ZUP_TO_YUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

GRAPHML_NS = "http://graphml.graphdrawing.org/xmlns"
GRAPHML_MEDIA_TYPE = "application/graphml+xml"
GLB_MEDIA_TYPE = "model/gltf-binary"
FRAME_NOTE = "y-up metres; converted from z-up by (x, y, z) -> (x, z, -y); yaw about +z -> about +y"

# XML 1.0 forbids most control characters even when escaped; labels are free text, so we swap
# them for U+FFFD rather than write a file no parser will open.
_XML_INVALID = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff\ud800-\udfff]")


# --------------------------------------------------------------------------- frames


def zup_to_yup(point: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """Map a z-up point or an ``[N, 3]`` array of them into the y-up glTF frame."""
    return np.asarray(point, dtype=np.float64) @ ZUP_TO_YUP.T


def yaw_rotation_yup(yaw: float) -> np.ndarray:
    """The 3x3 y-up rotation for a z-up yaw: the same angle about +y."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def object_transform_yup(obj: SceneObject) -> np.ndarray:
    """4x4 node matrix placing ``obj``'s box (centre and yaw) in the y-up frame."""
    matrix = np.eye(4)
    matrix[:3, :3] = yaw_rotation_yup(obj.yaw)
    matrix[:3, 3] = zup_to_yup(obj.center)
    return matrix


def extents_yup(obj: SceneObject) -> tuple[float, float, float]:
    """Box extents along the object's own y-up axes: ``(dx, dy, dz) -> (dx, dz, dy)``."""
    dx, dy, dz = obj.size
    return (dx, dz, dy)


def label_color(label: str) -> tuple[int, int, int, int]:
    """A stable RGBA colour per label, so the same class looks the same in every export."""
    hue = int.from_bytes(hashlib.sha1(label.encode("utf-8")).digest()[:2], "big") / 65535.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.65, 0.95)
    return (round(r * 255), round(g * 255), round(b * 255), 255)


# --------------------------------------------------------------------------- GraphML


@dataclass(frozen=True)
class _Key:
    id: str
    domain: str  # "graph" | "node" | "edge"
    name: str
    type: str  # GraphML attr.type


_GRAPHML_KEYS: tuple[_Key, ...] = (
    _Key("g_id", "graph", "id", "string"),
    _Key("g_created_at", "graph", "created_at", "string"),
    _Key("g_model", "graph", "model", "string"),
    _Key("g_frame", "graph", "frame", "string"),
    _Key("n_object_id", "node", "object_id", "int"),
    _Key("n_label", "node", "label", "string"),
    _Key("n_cx", "node", "center_x", "double"),
    _Key("n_cy", "node", "center_y", "double"),
    _Key("n_cz", "node", "center_z", "double"),
    _Key("n_sx", "node", "size_x", "double"),
    _Key("n_sy", "node", "size_y", "double"),
    _Key("n_sz", "node", "size_z", "double"),
    _Key("n_yaw", "node", "yaw", "double"),
    _Key("n_confidence", "node", "confidence", "double"),
    _Key("n_evidence", "node", "evidence", "double"),
    _Key("e_predicate", "edge", "predicate", "string"),
    _Key("e_confidence", "edge", "confidence", "double"),
    _Key("e_consistency", "edge", "consistency", "double"),
)


def xml_safe(text: str) -> str:
    """``text`` with characters XML 1.0 cannot carry replaced by U+FFFD."""
    return _XML_INVALID.sub("\ufffd", text)


_TEXT_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", "\r": "&#13;"}
_ATTR_ESCAPES = {**_TEXT_ESCAPES, '"': "&quot;", "\n": "&#10;", "\t": "&#9;"}
_TEXT_RE = re.compile("[&<>\r]")
_ATTR_RE = re.compile('[&<>\r"\n\t]')


def _text(value: str) -> str:
    """Element text: XML-safe, escaped; CR as a reference so parsers keep it (they fold raw CRs)."""
    return _TEXT_RE.sub(lambda m: _TEXT_ESCAPES[m.group()], xml_safe(value))


def _attr(value: str) -> str:
    """Attribute value: as :func:`_text`, and quotes, tabs and newlines (parsers fold them to spaces)."""
    return _ATTR_RE.sub(lambda m: _ATTR_ESCAPES[m.group()], xml_safe(value))


def _data(key: str, value: object) -> str:
    return f'<data key="{key}">{_text(value if isinstance(value, str) else repr(value))}</data>'


def graphml_node_id(object_id: int) -> str:
    """The GraphML node id of a scene object (``n<id>``)."""
    return f"n{object_id}"


def to_graphml(graph: SceneGraph) -> str:
    """The graph as a directed GraphML document: one node per object, one edge per relationship.

    Parallel edges (two predicates between the same pair) are kept; each edge has its own id.
    Coordinates stay in the graph's z-up frame. Written as text directly (not via ElementTree):
    5x faster for large graphs, and every string goes through the same two escapers.
    """
    out = ['<?xml version="1.0" encoding="UTF-8"?>', f'<graphml xmlns="{GRAPHML_NS}">']
    for key in _GRAPHML_KEYS:
        out.append(f'  <key id="{key.id}" for="{key.domain}" attr.name="{key.name}" attr.type="{key.type}" />')
    out.append(f'  <graph id="{_attr(graph.id)}" edgedefault="directed">')
    out.append("    " + _data("g_id", graph.id))
    out.append("    " + _data("g_created_at", graph.created_at.isoformat()))
    out.append("    " + _data("g_model", f"{graph.model.name}@{graph.model.version}"))
    out.append("    " + _data("g_frame", f"units={graph.frame.units} up={graph.frame.up}"))
    for obj in graph.objects:
        (cx, cy, cz), (sx, sy, sz) = obj.center, obj.size
        fields = [
            _data("n_object_id", obj.id), _data("n_label", obj.label),
            _data("n_cx", float(cx)), _data("n_cy", float(cy)), _data("n_cz", float(cz)),
            _data("n_sx", float(sx)), _data("n_sy", float(sy)), _data("n_sz", float(sz)),
            _data("n_yaw", float(obj.yaw)),
        ]
        if obj.confidence is not None:
            fields.append(_data("n_confidence", float(obj.confidence)))
        if obj.evidence is not None:
            fields.append(_data("n_evidence", float(obj.evidence)))
        out.append(f'    <node id="{graphml_node_id(obj.id)}">' + "".join(fields) + "</node>")
    for index, rel in enumerate(graph.relationships):
        fields = [_data("e_predicate", rel.predicate)]
        if rel.confidence is not None:
            fields.append(_data("e_confidence", float(rel.confidence)))
        if rel.consistency is not None:
            fields.append(_data("e_consistency", float(rel.consistency)))
        out.append(
            f'    <edge id="e{index}" source="{graphml_node_id(rel.subject)}" target="{graphml_node_id(rel.object)}">'
            + "".join(fields) + "</edge>"
        )
    out += ["  </graph>", "</graphml>", ""]
    return "\n".join(out)


# --------------------------------------------------------------------------- GLB


def glb_node_name(obj: SceneObject) -> str:
    """The GLB node name of an object: ``"<label> #<id>"`` (engines show node names as labels)."""
    return f"{obj.label} #{obj.id}"


RELATIONSHIPS_NODE = "relationships"
OUTLINE_SUFFIX = " outline"
# The room's shell: drawn nearly clear with its edges outlined, so it frames the room instead of hiding it.
SHELL_LABELS = frozenset({"wall", "floor", "ceiling", "shower wall", "shower floor"})
OBJECT_ALPHA = 0.55
SHELL_ALPHA = 0.06


def relationship_node_name(index: int, rel: Relationship, objects: dict[int, SceneObject]) -> str:
    """``"<subject node> <predicate> <object node>"``, with the index when one pair has the same predicate twice."""
    return f"{glb_node_name(objects[rel.subject])} {rel.predicate} {glb_node_name(objects[rel.object])} [{index}]"


def is_shell(label: str) -> bool:
    return " ".join(label.lower().split()) in SHELL_LABELS


def object_node_matrix_yup(obj: SceneObject) -> np.ndarray:
    """The GLB node matrix of ``obj``: placement (:func:`object_transform_yup`) times its extents.

    Boxes share one unit mesh per label, so the extents live in the node's scale.
    """
    matrix = object_transform_yup(obj)
    matrix[:3, :3] = matrix[:3, :3] * np.array(extents_yup(obj))  # scale the columns: R @ diag(size)
    return matrix


def _material(label: str, alpha: float):
    from trimesh.visual.material import PBRMaterial

    r, g, b, _ = label_color(label)
    return PBRMaterial(name=label, baseColorFactor=[r, g, b, round(alpha * 255)], alphaMode="BLEND",
                       doubleSided=True, metallicFactor=0.0, roughnessFactor=0.9)


def _unit_box_outline(color: tuple[int, int, int, int]):
    import trimesh
    from trimesh.path import Path3D
    from trimesh.path.entities import Line

    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    # the 12 box edges are the unique edges along one axis (the rest are face diagonals)
    edges = [e for e in box.edges_unique if np.count_nonzero(box.vertices[e[0]] != box.vertices[e[1]]) == 1]
    path = Path3D(entities=[Line(points=list(e)) for e in edges], vertices=box.vertices.copy(), process=False)
    path.colors = np.tile(np.array(color, dtype=np.uint8), (len(edges), 1))
    return path


def _segment(start: np.ndarray, end: np.ndarray, color: tuple[int, int, int, int]):
    from trimesh.path import Path3D
    from trimesh.path.entities import Line

    path = Path3D(entities=[Line(points=[0, 1])], vertices=np.stack([start, end]), process=False)
    path.colors = np.array([color], dtype=np.uint8)
    return path


def to_glb(graph: SceneGraph, *, include_edges: bool = True) -> bytes:
    """The graph as a binary glTF scene in the y-up frame (see the module docstring).

    Each object is one node named by :func:`glb_node_name` whose ``extras`` are the object's schema
    fields (``id``, ``label``, ``confidence`` and any optional field such as ``evidence``), placed,
    turned and scaled by :func:`object_node_matrix_yup`, showing a unit box mesh shared by every
    object with that label, in a translucent material of the label's colour. The room's shell
    (:data:`SHELL_LABELS`) is nearly clear, with an ``"<name> outline"`` child node drawing the box
    edges. Each relationship whose ends are apart is one line node, subject centre to object centre,
    under a ``relationships`` group node, named by :func:`relationship_node_name`, with the
    relationship's fields as ``extras``. The scene ``extras`` hold the graph id, the frame
    conversion, and every object's and relationship's fields. Shared meshes keep a 1000-object
    export fast and small.
    """
    import trimesh  # heavy import; only exports need it

    scene = trimesh.Scene()
    boxes: dict[str, str] = {}  # label -> geometry name
    outlines: dict[str, str] = {}
    centers_yup: dict[int, np.ndarray] = {}
    node_extras: dict[str, dict[str, object]] = {}
    for obj in graph.objects:
        matrix = object_node_matrix_yup(obj)
        centers_yup[obj.id] = matrix[:3, 3]
        name = glb_node_name(obj)
        node_extras[name] = obj.model_dump(mode="json", exclude_none=True)
        shell = is_shell(obj.label)
        geom_name = boxes.get(obj.label)
        if geom_name is None:
            geom_name = boxes[obj.label] = f"box {len(boxes)}"
            box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
            box.visual = trimesh.visual.TextureVisuals(material=_material(obj.label, SHELL_ALPHA if shell else OBJECT_ALPHA))
            box.metadata.update({"label": obj.label})
            scene.add_geometry(box, node_name=name, geom_name=geom_name, transform=matrix)
        else:
            scene.graph.update(frame_from=scene.graph.base_frame, frame_to=name, matrix=matrix, geometry=geom_name)
        if shell:
            outline = outlines.get(obj.label)
            if outline is None:
                outline = outlines[obj.label] = f"outline {len(outlines)}"
                scene.add_geometry(_unit_box_outline(label_color(obj.label)), node_name=name + OUTLINE_SUFFIX,
                                   geom_name=outline, parent_node_name=name)
            else:
                scene.graph.update(frame_from=name, frame_to=name + OUTLINE_SUFFIX, geometry=outline)
    drawn: list[bool] = []
    objects = graph.object_by_id()
    for index, rel in enumerate(graph.relationships):
        start, end = centers_yup[rel.subject], centers_yup[rel.object]
        ok = include_edges and float(np.linalg.norm(end - start)) >= 1e-6  # zero-length: not a valid line
        drawn.append(ok)
        if not ok:
            continue
        if RELATIONSHIPS_NODE not in scene.graph.nodes:
            scene.graph.update(frame_from=scene.graph.base_frame, frame_to=RELATIONSHIPS_NODE)
        name = relationship_node_name(index, rel, objects)
        scene.add_geometry(_segment(start, end, label_color(rel.predicate)), node_name=name, geom_name=f"edge {index}",
                           parent_node_name=RELATIONSHIPS_NODE)
        node_extras[name] = rel.model_dump(mode="json", exclude_none=True)
    extras = _scene_extras(graph, drawn)
    scene.metadata.update(extras)
    if not scene.geometry:
        return _empty_glb(extras)  # trimesh refuses to export an empty scene
    return _with_node_extras(scene.export(file_type="glb"), node_extras)


def _scene_extras(graph: SceneGraph, drawn: list[bool]) -> dict[str, object]:
    return {
        "graph_id": graph.id,
        "frame": FRAME_NOTE,
        "objects": [
            {
                **o.model_dump(mode="json", exclude={"center", "size"}, exclude_none=True),
                "node": glb_node_name(o), "center_zup": list(o.center), "size_zup": list(o.size),
                "confidence": o.confidence,
            }
            for o in graph.objects
        ],
        "relationships": [
            {**r.model_dump(mode="json", exclude_none=True), "confidence": r.confidence, "drawn": d}
            for r, d in zip(graph.relationships, drawn, strict=True)
        ],
    }


def _glb_chunks(data: bytes) -> tuple[dict, bytes]:
    (json_length,) = struct.unpack_from("<I", data, 12)
    doc = json.loads(data[20:20 + json_length])
    return doc, data[20 + json_length:]


def _with_node_extras(data: bytes, extras: dict[str, dict[str, object]]) -> bytes:
    """``data`` with each named node's ``extras`` set (trimesh writes scene and mesh extras, not node ones)."""
    doc, rest = _glb_chunks(data)
    for node in doc.get("nodes", []):
        if node.get("name") in extras:
            node["extras"] = extras[node["name"]]
    chunk = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    chunk += b" " * (-len(chunk) % 4)
    total = 12 + 8 + len(chunk) + len(rest)
    return struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(chunk), b"JSON") + chunk + rest


def _empty_glb(extras: dict[str, object]) -> bytes:
    """A valid GLB with one empty scene: header, then one space-padded JSON chunk."""
    doc = {
        "asset": {"version": "2.0", "generator": "graphwrit3r"},
        "scene": 0,
        "scenes": [{"nodes": [], "extras": extras}],
    }
    chunk = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    chunk += b" " * (-len(chunk) % 4)
    total = 12 + 8 + len(chunk)
    return struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(chunk), b"JSON") + chunk

