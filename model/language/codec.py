"""Between scene graphs in metres and the decoder's compact binned JSON.

Positions are binned relative to the bin origin (the scan's minimum corner less a margin), so
the inverse adds the origin back and the output lands in the input frame.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import orjson

from graphwrit3r.schemas import (
    BinnedObject,
    BinnedRelationship,
    BinnedSceneGraph,
    BinRanges,
    Relationship,
    SceneGraph,
    SceneObject,
    wrap_yaw,
)
from graphwrit3r.schemas.options import GivenObject

_STRING = r'((?:[^"\\]|\\.)*)'
OBJECT_PATTERN = re.compile(
    r'\{"id":(\d+),"label":"' + _STRING + r'","center":\[(\d+),(\d+),(\d+)\],"size":\[(\d+),(\d+),(\d+)\],"yaw":(\d+)\}'
)
RELATIONSHIP_PATTERN = re.compile(r'\{"subject":(\d+),"predicate":"' + _STRING + r'","object":(\d+)\}')
RELATIONSHIPS_OPEN = '"relationships":['


def canonical_yaw(yaw: float) -> float:
    """Boxes are symmetric under a half turn; keep yaw in [-pi/2, pi/2) so one box has one code."""
    yaw = wrap_yaw(yaw)
    if yaw >= math.pi / 2:
        return yaw - math.pi
    if yaw < -math.pi / 2:
        return yaw + math.pi
    return yaw


def object_to_binned(obj: SceneObject | GivenObject, origin: Sequence[float], ranges: BinRanges, new_id: int) -> BinnedObject:
    return BinnedObject(
        id=new_id,
        label=obj.label,
        center=tuple(ranges.position_bin(c - o) for c, o in zip(obj.center, origin, strict=True)),
        size=tuple(ranges.size_bin(s) for s in obj.size),
        yaw=ranges.angle_bin(canonical_yaw(obj.yaw)),
    )


def graph_to_binned(graph: SceneGraph, origin: Sequence[float], ranges: BinRanges) -> BinnedSceneGraph:
    """The training target for a ground-truth graph; object ids are renumbered 0..n-1 in list order."""
    renumber = {obj.id: index for index, obj in enumerate(graph.objects)}
    objects = [object_to_binned(obj, origin, ranges, renumber[obj.id]) for obj in graph.objects]
    relationships = [
        BinnedRelationship(subject=renumber[r.subject], predicate=r.predicate, object=renumber[r.object])
        for r in graph.relationships
    ]
    return BinnedSceneGraph(objects=objects, relationships=relationships)


def _dumps(value: object) -> str:
    return orjson.dumps(value).decode()


def object_text(obj: BinnedObject) -> str:
    return (
        f'{{"id":{obj.id},"label":{_dumps(obj.label)},"center":[{",".join(map(str, obj.center))}],'
        f'"size":[{",".join(map(str, obj.size))}],"yaw":{obj.yaw}}}'
    )


def relationship_text(rel: BinnedRelationship) -> str:
    return f'{{"subject":{rel.subject},"predicate":{_dumps(rel.predicate)},"object":{rel.object}}}'


def objects_prefix_text(objects: Sequence[BinnedObject]) -> str:
    """Everything up to and including the opening of the relationships array."""
    return '{"objects":[' + ",".join(object_text(o) for o in objects) + '],"relationships":['


def binned_to_text(graph: BinnedSceneGraph) -> str:
    """Compact JSON with the schema's key order, no whitespace."""
    return objects_prefix_text(graph.objects) + ",".join(relationship_text(r) for r in graph.relationships) + "]}"


def _unescape(raw: str) -> str:
    return orjson.loads(f'"{raw}"')


def _groups(match: re.Match) -> list[str]:
    """Match groups as text, whether the pattern ran over str or UTF-8 bytes."""
    return [g.decode("utf-8", errors="replace") if isinstance(g, bytes) else g for g in match.groups()]


def parse_object(match: re.Match) -> BinnedObject:
    g = _groups(match)
    return BinnedObject(
        id=int(g[0]),
        label=_unescape(g[1]),
        center=(int(g[2]), int(g[3]), int(g[4])),
        size=(int(g[5]), int(g[6]), int(g[7])),
        yaw=int(g[8]),
    )


def parse_relationship(match: re.Match) -> BinnedRelationship:
    g = _groups(match)
    return BinnedRelationship(subject=int(g[0]), predicate=_unescape(g[1]), object=int(g[2]))


def binned_object_to_scene(obj: BinnedObject, origin: Sequence[float], ranges: BinRanges, confidence: float | None) -> SceneObject:
    return SceneObject(
        id=obj.id,
        label=obj.label,
        center=tuple(ranges.position_value(b) + o for b, o in zip(obj.center, origin, strict=True)),
        size=tuple(ranges.size_value(b) for b in obj.size),
        yaw=wrap_yaw(ranges.angle_value(obj.yaw)),
        confidence=confidence,
    )


def binned_relationship_to_scene(rel: BinnedRelationship, confidence: float | None) -> Relationship:
    return Relationship(subject=rel.subject, predicate=rel.predicate, object=rel.object, confidence=confidence)
