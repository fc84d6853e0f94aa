"""The compact, binned JSON the decoder emits, derived from :mod:`graph`, spelled in one table.

The model writes integers (bins) instead of metres, with fixed key order and no whitespace:
``{"objects":[{"id":0,"label":"chair","center":[i,j,k],"size":[a,b,c],"yaw":t}],
"relationships":[{"subject":0,"predicate":"standing on","object":3}]}``.

:data:`LANGUAGE` is that table: the two top-level keys and, per element, its slots in order (the
pydantic field, the JSON key, the kind of value). Every fixed piece of text is derived from it: the
grammars (``model/language/grammar.py``), the regexes, writer and parser (``model/language/codec.py``)
and the tokenizer's single-token pieces (``model/language/tokenizer.py``), so a change to the format
is one edit here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field

from .graph import LABEL_MAX_CHARS, PREDICATE_MAX_CHARS

NUM_BINS = 1280


@dataclass(frozen=True)
class BinRanges:
    """Value ranges of the bins: value = min + bin / num_bins * (max - min) (SpatialLM 1.1 defaults)."""

    num_bins: int = NUM_BINS
    world_min: float = 0.0
    world_max: float = 32.0
    size_min: float = 0.0
    size_max: float = 20.0
    angle_min: float = -2 * math.pi
    angle_max: float = 2 * math.pi

    def to_dict(self) -> dict:
        return asdict(self)

    def quantize(self, value: float, lo: float, hi: float) -> int:
        scaled = (value - lo) / (hi - lo) * self.num_bins
        return int(min(max(round(scaled), 0), self.num_bins - 1))

    def dequantize(self, bin_value: int, lo: float, hi: float) -> float:
        return lo + bin_value / self.num_bins * (hi - lo)

    def position_bin(self, metres: float) -> int:
        return self.quantize(metres, self.world_min, self.world_max)

    def position_value(self, b: int) -> float:
        return self.dequantize(b, self.world_min, self.world_max)

    def size_bin(self, metres: float) -> int:
        return self.quantize(metres, self.size_min, self.size_max)

    def size_value(self, b: int) -> float:
        # A zero bin would be a degenerate box; the schema wants sizes > 0.
        return max(self.dequantize(b, self.size_min, self.size_max), (self.size_max - self.size_min) / self.num_bins / 2)

    def angle_bin(self, radians: float) -> int:
        return self.quantize(radians, self.angle_min, self.angle_max)

    def angle_value(self, b: int) -> float:
        return self.dequantize(b, self.angle_min, self.angle_max)


class _Binned(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BinnedObject(_Binned):
    id: int = Field(ge=0)
    label: str = Field(min_length=1, max_length=LABEL_MAX_CHARS)
    center: tuple[int, int, int]
    size: tuple[int, int, int]
    yaw: int = Field(ge=0, le=NUM_BINS - 1)


class BinnedRelationship(_Binned):
    subject: int = Field(ge=0)
    predicate: str = Field(min_length=1, max_length=PREDICATE_MAX_CHARS)
    object: int = Field(ge=0)


class BinnedSceneGraph(_Binned):
    objects: list[BinnedObject] = Field(default_factory=list)
    relationships: list[BinnedRelationship] = Field(default_factory=list)



class SlotKind(StrEnum):
    """How a slot's value is spelled: an id or one bin (digits), a JSON string, or three bins ``[a,b,c]``."""

    ID = "id"
    BIN = "bin"
    TEXT = "text"
    BINS = "bins"


_OPENS = {SlotKind.TEXT: '"', SlotKind.BINS: "["}
_CLOSES = {SlotKind.TEXT: '"', SlotKind.BINS: "]"}


@dataclass(frozen=True)
class Slot:
    """One field of an element: the pydantic field it fills, the JSON key written, how the value is spelled."""

    attribute: str
    key: str
    kind: SlotKind


def element_pieces(slots: tuple[Slot, ...]) -> tuple[str, ...]:
    """The fixed text before each slot's value, then the text that closes the element (len(slots) + 1)."""
    pieces, closing = [], ""
    for index, slot in enumerate(slots):
        lead = "{" if index == 0 else closing + ","
        pieces.append(f'{lead}"{slot.key}":{_OPENS.get(slot.kind, "")}')
        closing = _CLOSES.get(slot.kind, "")
    pieces.append(closing + "}")
    return tuple(pieces)


@dataclass(frozen=True)
class Language:
    """The table of the output language; everything else about its spelling is derived."""

    objects_key: str = "objects"
    relationships_key: str = "relationships"
    object_slots: tuple[Slot, ...] = (
        Slot("id", "id", SlotKind.ID),
        Slot("label", "label", SlotKind.TEXT),
        Slot("center", "center", SlotKind.BINS),
        Slot("size", "size", SlotKind.BINS),
        Slot("yaw", "yaw", SlotKind.BIN),
    )
    relationship_slots: tuple[Slot, ...] = (
        Slot("subject", "subject", SlotKind.ID),
        Slot("predicate", "predicate", SlotKind.TEXT),
        Slot("object", "object", SlotKind.ID),
    )

    def __post_init__(self) -> None:
        # The grammars force each object's id first and build each relationship as (id, text, id).
        if self.object_slots[0].kind != SlotKind.ID:
            raise ValueError("an object starts with its id")
        if [s.kind for s in self.relationship_slots] != [SlotKind.ID, SlotKind.TEXT, SlotKind.ID]:
            raise ValueError("a relationship is (subject id, predicate text, object id)")

    @property
    def graph_open(self) -> str:
        return '{"' + self.objects_key + '":['

    @property
    def relationships_open(self) -> str:
        """Closes the objects array and opens the relationships array."""
        return '],"' + self.relationships_key + '":['

    @property
    def graph_close(self) -> str:
        return "]}"

    @property
    def object_pieces(self) -> tuple[str, ...]:
        return element_pieces(self.object_slots)

    @property
    def relationship_pieces(self) -> tuple[str, ...]:
        return element_pieces(self.relationship_slots)

    def token_pieces(self) -> tuple[str, ...]:
        """Every fixed piece the tokenizer makes one token, in the order it adds them."""
        obj, rel = self.object_pieces, self.relationship_pieces
        return (
            self.graph_open, self.graph_open + "]",
            obj[0], obj[-1] + "," + obj[0], *obj[1:-1], obj[-1] + self.relationships_open, self.relationships_open,
            rel[0], rel[-1] + "," + rel[0], *rel[1:-1], rel[-1] + self.graph_close, self.graph_close,
            "}", "]", ",",
        )


LANGUAGE = Language()
if tuple(s.attribute for s in LANGUAGE.object_slots) != tuple(BinnedObject.model_fields) or tuple(
    s.attribute for s in LANGUAGE.relationship_slots
) != tuple(BinnedRelationship.model_fields):
    raise RuntimeError("the language table and the Binned* models name different fields")
