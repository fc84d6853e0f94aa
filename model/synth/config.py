"""Typed knobs of the procedural room generator.

Every limit the generator honours lives here, so the training loop, the CLI and the tests
can change them without touching the generator (and so bad values fail fast, in one place).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from graphwrit3r.schemas.box_convention import BOX_CONVENTIONS

MIN_MAX_OBJECTS = 9  # the largest shell: floor, ceiling, six walls, one door
MAX_EXTENT_XY = 32.0  # the model's position bins span 0-32 m
MAX_HOLES = 10_000
MAX_PLACEMENT_TRIES = 1_000  # bounds the time a cramped room can take
RELATION_SETS = ("v2", "3dssg")  # see relations.py
MAX_SAMPLES = 2_000_000  # per modality: bounds memory (about 100 bytes per sample while generating)
MAX_SIZE_SPREAD = 1.0  # a factor of at most 2 either way per axis
FURNITURE_SCALE_RANGE = (0.25, 4.0)
MAX_CLUTTER = 200
STYLE_FAMILIES = ("train", "heldout")
V2_ROOM_TYPES = ("bedroom", "living room", "office", "dining room")
ROOM_TYPES = V2_ROOM_TYPES + ("kitchen", "bathroom", "hallway")


class SynthConfigError(ValueError):
    """An invalid :class:`SynthConfig`; ``code`` is stable and machine-readable."""

    code = "synth_config_invalid"

    def __init__(self, message: str) -> None:
        super().__init__(f"{self.code}: {message}")
        self.message = message


@dataclass(frozen=True)
class SynthConfig:
    """Sizes, counts and scan-imperfection levels of generated scenes (metres, counts, fractions)."""

    # objects per scene (a target: structure always comes first, small objects fill up to it)
    min_objects: int = 8
    max_objects: int = 25
    # room shape
    room_min_side: float = 3.0
    room_max_side: float = 8.0
    max_extent_xy: float = 12.0  # the rotated room (walls included) fits in this square
    wall_height_range: tuple[float, float] = (2.4, 3.1)
    wall_thickness: float = 0.1
    floor_thickness: float = 0.05
    l_shape_probability: float = 0.35
    rotate_probability: float = 0.5  # otherwise the room is axis-aligned
    ceiling_probability: float = 0.3
    room_margin_range: tuple[float, float] = (0.2, 1.0)  # world offset of the room's bounding box
    # point cloud
    points_per_m2: float = 300.0
    min_points: int = 20_000
    max_points: int = 60_000
    depth_noise_m: float = 0.005
    hole_count_range: tuple[int, int] = (4, 16)
    hole_radius_range: tuple[float, float] = (0.04, 0.2)  # holes are clipped to their 0.5 m patch
    density_variation: float = 0.5  # 0: uniform density; 1: some regions drop to empty
    contact_margin_m: float = 0.003  # surface points this close to another solid are not visible
    # which modalities to build (a training step that drops one can skip its cost); the other is None
    make_point_cloud: bool = True
    make_gaussians: bool = True
    # gaussian splats
    splats_per_m2: float = 300.0
    min_splats: int = 20_000
    max_splats: int = 60_000
    floater_fraction: float = 0.02
    blur_fraction: float = 0.1
    # relationships
    close_by_distance: float = 0.5
    bigger_ratio: float = 2.0
    max_relations_per_subject: int = 3
    relation_set: str = "v2"  # "v2": the nine predicates of generator v2; "3dssg": every predicate the boxes decide
    # placement effort (bounded rejection sampling)
    placement_tries: int = 25
    # generator v3 content (README.md, "Generator v3"); the defaults reproduce the v2 scenes byte for byte
    size_spread: float = 0.0  # per-axis log-uniform factor in [1/(1+s), 1+s] around each class's anchor size
    furniture_scale: float = 1.0  # fixed factor on every piece of furniture and its small objects
    off_axis_probability: float = 0.0  # share of free-standing furniture turned to a random yaw
    free_standing_range: tuple[int, int] = (0, 0)  # extra pieces standing free on the floor (not at a wall)
    clutter_count_range: tuple[int, int] = (0, 0)  # unlabelled clutter items (not in the graph, object id -1)
    shelf_variety: float = 0.0  # probability that a shelf board holds mixed things or nothing instead of books
    room_types: tuple[str, ...] = V2_ROOM_TYPES  # drawn uniformly; other lists draw the type before the shape
    variant_probability: float = 0.0  # share of pieces built by another construction (variants.py) than v2's
    style_family: str = "train"  # "heldout": colours and constructions that "train" never draws (a style test)
    # scan imperfections (scan_artifacts.py): 0 keeps scans clean; 1 draws the training distribution
    scan_artifact_strength: float = 0.0
    # share of those scans with doors opened onto a corridor (random_artifacts); models trained on 0.5
    # still read the room's walls off a corridor's far surfaces (docs/robustness.md, "corridor")
    corridor_scan_share: float = 0.5
    # True: an opened door stands open one way in both modalities (apply_artifacts' shared_openings);
    # False keeps generator v4, whose point cloud and splats each opened it their own way
    shared_door_openings: bool = False
    # what a ground-truth box measures (schemas/box_convention.py); "observed" is generator v4
    box_convention: str = "construction"

    def __post_init__(self) -> None:
        for f in fields(self):  # JSON gives lists: store tuples so equal configs compare equal
            if isinstance(getattr(self, f.name), list):
                object.__setattr__(self, f.name, tuple(getattr(self, f.name)))
        if not 1 <= self.min_objects <= self.max_objects:
            raise SynthConfigError("need 1 <= min_objects <= max_objects")
        if self.max_objects < MIN_MAX_OBJECTS:
            raise SynthConfigError(f"max_objects must be >= {MIN_MAX_OBJECTS} (floor, ceiling, 6 walls and a door)")
        if not 0 < self.max_extent_xy <= MAX_EXTENT_XY or self.room_max_side > self.max_extent_xy:
            raise SynthConfigError(f"need room_max_side <= max_extent_xy <= {MAX_EXTENT_XY} m")
        if self.max_points > MAX_SAMPLES or self.max_splats > MAX_SAMPLES:
            raise SynthConfigError(f"max_points and max_splats must be <= {MAX_SAMPLES}")
        if not 0 <= self.hole_count_range[0] <= self.hole_count_range[1] <= MAX_HOLES:
            raise SynthConfigError(f"hole_count_range must be increasing, within 0..{MAX_HOLES}")
        if not 0 < self.hole_radius_range[0] <= self.hole_radius_range[1]:
            raise SynthConfigError("hole_radius_range must be increasing and > 0")
        if not 1 <= self.placement_tries <= MAX_PLACEMENT_TRIES or self.max_relations_per_subject < 1:
            raise SynthConfigError(f"placement_tries must be in 1..{MAX_PLACEMENT_TRIES}, "
                                   "max_relations_per_subject >= 1")
        if not 0 < self.room_min_side <= self.room_max_side:
            raise SynthConfigError("need 0 < room_min_side <= room_max_side")
        if self.wall_height_range[0] <= 0 or self.wall_height_range[0] > self.wall_height_range[1]:
            raise SynthConfigError("wall_height_range must be increasing and positive")
        if self.wall_height_range[1] + 2 * self.floor_thickness > 3.5:
            raise SynthConfigError("rooms must fit in 3.5 m of height")
        if not 0 < self.min_points <= self.max_points or not 0 < self.min_splats <= self.max_splats:
            raise SynthConfigError("need 0 < min <= max for point and splat counts")
        for name in ("l_shape_probability", "rotate_probability", "ceiling_probability",
                     "density_variation", "floater_fraction", "blur_fraction", "scan_artifact_strength",
                     "corridor_scan_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise SynthConfigError(f"{name} must be in [0, 1]")
        if self.relation_set not in RELATION_SETS:
            raise SynthConfigError(f"relation_set must be one of {', '.join(RELATION_SETS)}")
        if not (self.make_point_cloud or self.make_gaussians):
            raise SynthConfigError("at least one of make_point_cloud and make_gaussians must be set")
        if self.points_per_m2 <= 0 or self.splats_per_m2 <= 0:
            raise SynthConfigError("densities must be positive")
        if self.depth_noise_m < 0 or self.contact_margin_m < 0:
            raise SynthConfigError("noise and margins must be >= 0")
        self._check_v3()

    def _check_v3(self) -> None:
        if not 0.0 <= self.size_spread <= MAX_SIZE_SPREAD:
            raise SynthConfigError(f"size_spread must be in [0, {MAX_SIZE_SPREAD}]")
        lo, hi = FURNITURE_SCALE_RANGE
        if not lo <= self.furniture_scale <= hi:
            raise SynthConfigError(f"furniture_scale must be in [{lo}, {hi}]")
        for name in ("off_axis_probability", "shelf_variety", "variant_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise SynthConfigError(f"{name} must be in [0, 1]")
        for name in ("clutter_count_range", "free_standing_range"):
            r = getattr(self, name)
            if len(r) != 2 or not 0 <= r[0] <= r[1] <= MAX_CLUTTER:
                raise SynthConfigError(f"{name} must be two increasing counts within 0..{MAX_CLUTTER}")
        if not self.room_types or not set(self.room_types) <= set(ROOM_TYPES):
            raise SynthConfigError(f"room_types must be a non-empty list of {list(ROOM_TYPES)}")
        if self.style_family not in STYLE_FAMILIES:
            raise SynthConfigError(f"style_family must be one of {list(STYLE_FAMILIES)}")
        if self.box_convention not in BOX_CONVENTIONS:
            raise SynthConfigError(f"box_convention must be one of {list(BOX_CONVENTIONS)}")

    @property
    def generator_version(self) -> str:
        """"4" with observed boxes, "3" once any v3 setting is on, else "2" (recorded in the graphs and the
        training provenance)."""
        if self.box_convention == "observed":
            return "4"
        v2 = SynthConfig.__dataclass_fields__
        return "3" if any(getattr(self, name) != v2[name].default for name in V3_FIELDS) else "2"

    @classmethod
    def preset(cls, name: str, **overrides) -> SynthConfig:
        """A named generator preset (``GENERATOR_PRESETS``) with ``overrides`` on top."""
        if name not in GENERATOR_PRESETS:
            raise SynthConfigError(f"unknown generator preset {name!r}; known: {sorted(GENERATOR_PRESETS)}")
        return cls(**(GENERATOR_PRESETS[name] | overrides))


V3_FIELDS = ("size_spread", "furniture_scale", "off_axis_probability", "free_standing_range", "clutter_count_range",
             "shelf_variety", "room_types", "variant_probability", "style_family", "scan_artifact_strength")

# Keyword overrides of SynthConfig, plain JSON values so a training config's "synth" block can hold them.
GENERATOR_PRESETS: dict[str, dict] = {
    "v2": {},
    "v3": {
        "size_spread": 0.35,
        "off_axis_probability": 0.35,  # ~30 % of the placed free-standing pieces (turned ones collide more)
        "free_standing_range": [1, 3],
        "clutter_count_range": [2, 8],
        "shelf_variety": 0.5,
        "room_types": list(ROOM_TYPES),
        "variant_probability": 0.5,
    },
}
# the held-out style test: v3 rooms whose colours and constructions the v3 training stream never draws
GENERATOR_PRESETS["v3-heldout"] = GENERATOR_PRESETS["v3"] | {"style_family": "heldout"}
# v4: v3's rooms with boxes in the observed convention of real annotations (schemas/box_convention.py)
GENERATOR_PRESETS["v4"] = GENERATOR_PRESETS["v3"] | {"box_convention": "observed"}
GENERATOR_PRESETS["v4-heldout"] = GENERATOR_PRESETS["v4"] | {"style_family": "heldout"}
