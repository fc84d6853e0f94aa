"""Request-time decoding options, shared by the Python API, the HTTP API and the clients."""

from __future__ import annotations

from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .graph import LABEL_MAX_CHARS, MAX_ID, PREDICATE_MAX_CHARS, Size3, Vec3

MAX_OBJECTS = 1000
MAX_RELATIONSHIPS = 10000
MAX_LABELS = 2000
MAX_PREDICATES = 500


class RelationPass(StrEnum):
    """When the relationships are decoded (see ``GenerateOptions.relation_pass``)."""

    SEPARATE = "separate"
    JOINT = "joint"


class Grounding(StrEnum):
    """Whether decoded elements are checked against the scan (see ``GenerateOptions.grounding``)."""

    ON = "on"
    OFF = "off"


class BoxFit(StrEnum):
    """Whether decoded boxes are fitted to the scan (see ``GenerateOptions.box_fit``)."""

    OFF = "off"
    SCAN = "scan"


DEFAULT_MIN_EVIDENCE = 0.4  # measured on perturbed test rooms and non-room scans, see docs/grounding.md
DEFAULT_NON_ROOM_MIN_EVIDENCE = 0.7  # measured on generated non-room scans and v3 rooms, see docs/grounding.md


class UpAxis(StrEnum):
    """Which axis of the uploaded scan points up (see ``GenerateOptions.up_axis``)."""

    Z = "z"
    Y = "y"
    NEG_Y = "-y"
    AUTO = "auto"


class Partition(StrEnum):
    """Whether a scan is split into rooms before decoding (see ``GenerateOptions.partition``)."""

    AUTO = "auto"
    OFF = "off"
    ROOMS = "rooms"
    TILES = "tiles"


class GivenObject(BaseModel):
    """An object supplied by the caller for relation-only decoding (the paper's dagger variant)."""

    model_config = ConfigDict(extra="forbid")

    id: int = Field(ge=0, le=MAX_ID)
    label: str = Field(min_length=1, max_length=LABEL_MAX_CHARS)
    center: Vec3
    size: Size3
    yaw: float = Field(default=0.0, allow_inf_nan=False)


class GenerateOptions(BaseModel):
    """How to decode one scene. Every limit closes the JSON cleanly instead of truncating it."""

    model_config = ConfigDict(extra="forbid")

    max_objects: int = Field(default=100, ge=0, le=MAX_OBJECTS)
    max_relationships: int = Field(default=300, ge=0, le=MAX_RELATIONSHIPS)
    max_new_tokens: int = Field(default=8192, ge=16, le=65536)
    labels: list[str] | None = Field(
        default=None, description="Restrict object labels to this list.", max_length=MAX_LABELS
    )
    predicates: list[str] | None = Field(
        default=None, description="Restrict predicates to this list.", max_length=MAX_PREDICATES
    )
    open_vocabulary: bool = Field(
        default=False,
        description=(
            "Let labels and predicates be any text. By default a model that declares the words it was trained"
            " on (the bundled one: the 160 3DSSG classes and 26 predicates) writes only those, unless"
            " labels/predicates are given; a model that declares none is always open."
        ),
    )
    objects: list[GivenObject] | None = Field(
        default=None,
        description="Relation-only mode: decode only relationships among these objects (at most max_objects's limit).",
        max_length=MAX_OBJECTS,
    )
    merge_iou: float | None = Field(
        default=0.25,
        ge=0.0,
        le=1.0,
        description=(
            "An object whose label matches an earlier decoded object and whose 3D IoU with it is above this"
            " is merged into it (its relationships move to the earlier object). null keeps every decoded object."
            " Not applied to the given objects of relation-only mode."
        ),
    )
    max_repeats: int | None = Field(
        default=3,
        ge=1,
        le=1000,
        description=(
            "End the objects section once this many objects in a row each repeated an earlier one (merged"
            " by merge_iou): the decoder is looping, not finding objects. null never ends it early; no effect"
            " when merge_iou is null."
        ),
    )
    align_walls: bool = Field(
        default=True,
        description=(
            "Turn the scan about z so that its walls run along x and y before decoding (the model reads"
            " axis-aligned rooms best); the graph is in the input frame either way. false decodes the scan as uploaded."
        ),
    )
    up_axis: UpAxis = Field(
        default=UpAxis.AUTO,
        description=(
            "Which axis of the scan points up: z (used as is), y (many mesh tools), -y (COLMAP and most"
            " splat captures), or auto (default): measured from the floor and walls, choosing only between"
            " the file's z and its y. auto keeps the file's z (levelling a tilt of 0.5-5 degrees) unless the"
            " file's y spans a room's height (up to 3.5 m) and either z spans more than a storey (4 m), or the"
            " mass lies clearly low along y and evenly along z, or the furniture alone lies clearly more at one"
            " end of y than of z; scans that show no room keep the file's frame."
            " A y-up or y-down room that auto cannot tell from a z-up one is kept as it is: pass y or -y for"
            " those. Unless the scan is used as is, it is first turned so gravity points along -z; the graph"
            " is in that turned frame (z up, as always) and its frame.to_input says how to get back to the"
            " file's."
        ),
    )
    relation_pass: RelationPass = Field(
        default=RelationPass.SEPARATE,
        description=(
            "separate: once the objects are decoded and merged, the same model decodes the relationships in a"
            " second pass with those objects in its prompt (the relation-only prompt), so every relationship"
            " names a kept object and the ids it copies are the ones it reads; joint: the relationships follow"
            " the objects in the same pass. Ignored in relation-only mode."
        ),
    )
    grounding: Grounding = Field(
        default=Grounding.ON,
        description=(
            "on: every object gets an evidence score from the scan (points inside its box, observed surface,"
            " occupied interior) and every relationship a consistency score from the two boxes (null where"
            " geometry cannot judge the predicate); the graph warns when the scan shows no room."
            " off: no scores, nothing dropped (for speed comparisons)."
        ),
    )
    box_fit: BoxFit = Field(
        default=BoxFit.SCAN,
        description=(
            "scan: each kept furniture-like object's box (not walls, floors, ceilings, doors, windows) gets"
            " its faces moved onto the scan samples around it, in its own yaw frame, leaving out the floor,"
            " the decoded walls and the other objects' boxes; boxes with too few samples, or whose fit would"
            " change an extent beyond x0.6-x2.0, keep their decoded faces there. evidence_detail.box_fit"
            " says which boxes were refitted (1). off: boxes as decoded. Needs grounding on. See docs/decoding.md."
        ),
    )
    min_evidence: float | None = Field(
        default=DEFAULT_MIN_EVIDENCE,
        ge=0.0,
        le=1.0,
        description=(
            "Drop decoded objects whose evidence is below this (their relationships go with them); null keeps"
            " every object. Not applied to the given objects of relation-only mode, nor when grounding is off."
        ),
    )
    non_room_min_evidence: float | None = Field(
        default=DEFAULT_NON_ROOM_MIN_EVIDENCE,
        ge=0.0,
        le=1.0,
        description=(
            "When the scan shows no room (no floor plane or no walls: one object, an outdoor scene), the evidence"
            " every decoded object other than a floor on the scan's floor plane must reach instead (walls, doors,"
            " windows and ceilings are dropped there whatever their evidence). The no_room_structure warning lists"
            " what was dropped. null: only min_evidence applies. Ignored when min_evidence is null."
        ),
    )
    min_consistency: float | None = Field(
        default=None,
        ge=0.0,
        le=1.0,
        description="Drop relationships whose consistency is below this; null (the default) keeps them all.",
    )
    partition: Partition = Field(
        default=Partition.AUTO,
        description=(
            "Scans larger than one room (apartments, whole floors): rooms splits the scan at its walls and"
            " door openings (overlapping fixed tiles where it shows no walls), decodes each region as a room"
            " and merges the graphs, which then hold a rooms layer; tiles uses fixed tiles; off decodes the"
            " scan as one room; auto partitions scans wider than the server's room window. Ignored in"
            " relation-only mode. See docs/apartments.md."
        ),
    )
    temperature: float = Field(default=0.0, ge=0.0, le=5.0, description="0 means greedy.")
    top_p: float = Field(default=1.0, gt=0.0, le=1.0)
    seed: int | None = Field(default=None, ge=0, le=2**63 - 1)

    @model_validator(mode="after")
    def _check_lists(self) -> GenerateOptions:
        for name, limit in (("labels", LABEL_MAX_CHARS), ("predicates", PREDICATE_MAX_CHARS)):
            values = getattr(self, name)
            if values is None:
                continue
            if not values:
                raise ValueError(f"{name} must not be empty when given")
            for value in values:
                if not value.strip() or len(value) > limit or '"' in value or "\\" in value:
                    raise ValueError(f"{name}: {value!r} must be 1..{limit} chars without quotes or backslashes")
        if self.objects is not None:
            ids = [o.id for o in self.objects]
            if len(set(ids)) != len(ids):
                raise ValueError("objects: ids must be unique")
        return self
