"""Between scene graphs in metres and the decoder's compact binned JSON.

Positions are binned relative to the bin origin (the scan's minimum corner less a margin), so
the inverse adds the origin back and the output lands in the input frame. The writer, the
regexes and the parser are derived from the language table (``schemas/decoder_language.py``);
each takes a ``language`` so a changed table is tested end to end.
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
from graphwrit3r.schemas.decoder_language import LANGUAGE, Language, Slot, SlotKind
from graphwrit3r.schemas.options import GivenObject

_STRING = r'((?:[^"\\]|\\.)*)'
_SLOT_PATTERNS = {SlotKind.ID: r"(\d+)", SlotKind.BIN: r"(\d+)", SlotKind.TEXT: _STRING, SlotKind.BINS: r"(\d+),(\d+),(\d+)"}


def element_pattern(slots: tuple[Slot, ...], pieces: tuple[str, ...]) -> re.Pattern[str]:
    """The regex of one closed element: its fixed pieces escaped, one group per id, bin or string."""
    body = "".join(re.escape(piece) + _SLOT_PATTERNS[slot.kind] for slot, piece in zip(slots, pieces, strict=False))
    return re.compile(body + re.escape(pieces[-1]))


def object_pattern(language: Language = LANGUAGE) -> re.Pattern[str]:
    return element_pattern(language.object_slots, language.object_pieces)


def relationship_pattern(language: Language = LANGUAGE) -> re.Pattern[str]:
    return element_pattern(language.relationship_slots, language.relationship_pieces)


OBJECT_PATTERN = object_pattern()
RELATIONSHIP_PATTERN = relationship_pattern()
RELATIONSHIPS_OPEN = LANGUAGE.relationships_open.removeprefix("],")  # where the relationships begin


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


def _slot_text(kind: SlotKind, value: object) -> str:
    if kind == SlotKind.TEXT:
        return _dumps(value)[1:-1]  # the quotes belong to the fixed pieces around the slot
    if kind == SlotKind.BINS:
        return ",".join(map(str, value))
    return str(value)


def element_text(element: BinnedObject | BinnedRelationship, slots: tuple[Slot, ...], pieces: tuple[str, ...]) -> str:
    values = "".join(piece + _slot_text(slot.kind, getattr(element, slot.attribute))
                     for slot, piece in zip(slots, pieces, strict=False))
    return values + pieces[-1]


def object_text(obj: BinnedObject, language: Language = LANGUAGE) -> str:
    return element_text(obj, language.object_slots, language.object_pieces)


def relationship_text(rel: BinnedRelationship, language: Language = LANGUAGE) -> str:
    return element_text(rel, language.relationship_slots, language.relationship_pieces)


def objects_prefix_text(objects: Sequence[BinnedObject], language: Language = LANGUAGE) -> str:
    """Everything up to and including the opening of the relationships array."""
    return language.graph_open + ",".join(object_text(o, language) for o in objects) + language.relationships_open


def binned_to_text(graph: BinnedSceneGraph, language: Language = LANGUAGE) -> str:
    """Compact JSON with the schema's key order, no whitespace."""
    relationships = ",".join(relationship_text(r, language) for r in graph.relationships)
    return objects_prefix_text(graph.objects, language) + relationships + language.graph_close


def _unescape(raw: str) -> str:
    return orjson.loads(f'"{raw}"')


def _groups(match: re.Match) -> list[str]:
    """Match groups as text, whether the pattern ran over str or UTF-8 bytes."""
    return [g.decode("utf-8", errors="replace") if isinstance(g, bytes) else g for g in match.groups()]


def _slot_values(match: re.Match, slots: tuple[Slot, ...]) -> dict[str, object]:
    """The pydantic fields of one matched element, its groups read slot by slot."""
    groups = iter(_groups(match))
    values: dict[str, object] = {}
    for slot in slots:
        if slot.kind == SlotKind.TEXT:
            values[slot.attribute] = _unescape(next(groups))
        elif slot.kind == SlotKind.BINS:
            values[slot.attribute] = (int(next(groups)), int(next(groups)), int(next(groups)))
        else:
            values[slot.attribute] = int(next(groups))
    return values


def parse_object(match: re.Match, language: Language = LANGUAGE) -> BinnedObject:
    return BinnedObject(**_slot_values(match, language.object_slots))


def parse_relationship(match: re.Match, language: Language = LANGUAGE) -> BinnedRelationship:
    return BinnedRelationship(**_slot_values(match, language.relationship_slots))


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
