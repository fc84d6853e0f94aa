"""The scene-graph format every part of GraphWrit3R speaks (API, decoder, clients, docs).

Units are metres, z is up, yaw is radians about +z in (-pi, pi].
"""

from __future__ import annotations

import math
import uuid
from datetime import UTC, datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Probability = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]
Size3 = tuple[Positive, Positive, Positive]

LABEL_MAX_CHARS = 64
PREDICATE_MAX_CHARS = 64
MAX_ID = 2**53 - 1  # exactly representable in JavaScript clients


def _encodable(value: str) -> str:
    """Reject text that cannot be written as UTF-8 JSON (e.g. lone surrogates)."""
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ValueError("text must be valid Unicode (no lone surrogates)") from exc
    if not value.strip():
        raise ValueError("text must not be blank")
    return value


def wrap_yaw(yaw: float) -> float:
    """Map any angle to (-pi, pi], the schema's yaw range."""
    wrapped = math.remainder(yaw, 2 * math.pi)
    return math.pi if wrapped <= -math.pi else wrapped


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class SceneObject(_Strict):
    """One object: an oriented 3D box with a free-text label."""

    id: int = Field(ge=0, le=MAX_ID, description="Unique within the graph.")
    label: str = Field(min_length=1, max_length=LABEL_MAX_CHARS, description="Free-text category.")
    center: Vec3 = Field(description="Box centre [x, y, z] in metres.")
    size: Size3 = Field(description="Extents [dx, dy, dz] in metres along the object's own axes.")
    yaw: float = Field(gt=-math.pi, le=math.pi, allow_inf_nan=False, description="Radians about +z.")
    confidence: Probability | None = None
    evidence: Probability | None = Field(
        default=None,
        description="How well the scan supports the box (grounding; null when grounding was off). See docs/grounding.md.",
    )
    evidence_detail: dict[str, Finite] | None = Field(
        default=None,
        description="The raw grounding measures: points (samples inside), surface (observed share), interior (core share).",
        max_length=16,
    )

    _label_ok = field_validator("label")(_encodable)


class Relationship(_Strict):
    """A directed edge: ``subject`` --predicate--> ``object`` (e.g. chair standing on floor)."""

    subject: int = Field(ge=0, le=MAX_ID)
    predicate: str = Field(min_length=1, max_length=PREDICATE_MAX_CHARS)
    object: int = Field(ge=0, le=MAX_ID)
    confidence: Probability | None = None
    consistency: Probability | None = Field(
        default=None,
        description="How well the two boxes bear out the predicate (grounding); null where geometry cannot judge it or grounding was off.",
    )

    _predicate_ok = field_validator("predicate")(_encodable)

    @model_validator(mode="after")
    def _no_self_loop(self) -> Relationship:
        if self.subject == self.object:
            raise ValueError(f"relationship {self.predicate!r} is a self-loop on object {self.subject}")
        return self


class ModelInfo(_Strict):
    name: str = "unknown"
    version: str = "0"


Row4 = tuple[Finite, Finite, Finite, Finite]
Matrix4 = tuple[Row4, Row4, Row4, Row4]


class Frame(_Strict):
    """The graph's coordinate frame: metres, z up (gravity along -z)."""

    units: Literal["m"] = "m"
    up: Literal["+z"] = "+z"
    to_input: Matrix4 | None = Field(
        default=None,
        exclude_if=lambda value: value is None,  # graphs in the scan's own frame serialise as before
        description=(
            "Row-major 4x4 rigid transform from this graph's frame to the uploaded scan's frame"
            " (p_scan = M [p_graph, 1]); set when the scan was turned to put gravity along -z"
            " (GenerateOptions.up_axis), absent when the graph is in the scan's own frame."
        ),
    )


class ScanInput(_Strict):
    """What one uploaded file held, and what cleaning kept."""

    modality: Literal["point_cloud", "gaussians"]
    format: str
    count: int = Field(ge=0, description="Elements as stored in the file.")
    kept: int = Field(ge=0, description="Elements after cleaning.")
    dropped: dict[str, int] = Field(default_factory=dict, description="Dropped elements by reason.")


MAX_WARNING_LABELS = 64


class GraphWarning(_Strict):
    """Something the reader of a graph must know about it (e.g. the scan does not look like a room)."""

    code: str = Field(min_length=1, max_length=64, pattern=r"^[a-z][a-z0-9_]*$", description="Stable, machine-readable.")
    message: str = Field(min_length=1, max_length=500)
    dropped: dict[str, int] | None = Field(
        default=None,
        max_length=MAX_WARNING_LABELS,
        description="Decoded objects the warning's rule dropped, as label -> count (e.g. the room a model invents around one object).",
    )


# --- rooms layer (issue 30: scans larger than one room are partitioned, decoded per room, merged) ---
ROOM_MAX_VERTICES = 256
MAX_ROOMS = 256
Point2 = tuple[Finite, Finite]


class Room(_Strict):
    """One room (or region) of a partitioned scan: its floor outline and the objects inside it."""

    id: int = Field(ge=0, le=MAX_ID, description="Unique among the rooms; a separate id space from the objects.")
    label: str = Field(default="room", min_length=1, max_length=LABEL_MAX_CHARS, description="e.g. room, corridor, tile.")
    polygon: list[Point2] = Field(
        min_length=3, max_length=ROOM_MAX_VERTICES,
        description="Floor outline [[x, y], ...] in metres in the graph frame, counter-clockwise.",
    )
    objects: list[int] = Field(
        default_factory=list, description="Ids of the objects inside this room (the room -> object containment layer)."
    )

    _label_ok = field_validator("label")(_encodable)


def _no_rooms(value: list) -> bool:
    return not value


def _new_id() -> str:
    return uuid.uuid4().hex


def _now() -> datetime:
    return datetime.now(UTC)


class SceneGraph(_Strict):
    """A whole scene: objects, relationships among them, and where they came from."""

    id: str = Field(default_factory=_new_id, min_length=1, max_length=128)
    created_at: datetime = Field(default_factory=_now)
    model: ModelInfo = Field(default_factory=ModelInfo)
    frame: Frame = Field(default_factory=Frame)
    inputs: list[ScanInput] = Field(default_factory=list)
    objects: list[SceneObject] = Field(default_factory=list)
    relationships: list[Relationship] = Field(default_factory=list)
    timings_ms: dict[str, Finite] = Field(default_factory=dict)
    warnings: list[GraphWarning] = Field(default_factory=list, max_length=100)
    rooms: list[Room] = Field(
        default_factory=list,
        max_length=MAX_ROOMS,
        exclude_if=_no_rooms,  # single-room graphs serialise as before
        description="Rooms of a partitioned scan (optional layer above the objects); empty for one-room scans.",
    )

    @model_validator(mode="after")
    def _ids_consistent(self) -> SceneGraph:
        ids = [obj.id for obj in self.objects]
        if len(set(ids)) != len(ids):
            raise ValueError("object ids must be unique")
        known = set(ids)
        for rel in self.relationships:
            for end in (rel.subject, rel.object):
                if end not in known:
                    raise ValueError(f"relationship names object {end}, which is not in the graph")
        room_ids = [room.id for room in self.rooms]
        if len(set(room_ids)) != len(room_ids):
            raise ValueError("room ids must be unique")
        for room in self.rooms:
            if missing := set(room.objects) - known:
                raise ValueError(f"room {room.id} names objects {sorted(missing)[:5]}, which are not in the graph")
        return self

    def object_by_id(self) -> dict[int, SceneObject]:
        return {obj.id: obj for obj in self.objects}
