"""Grounding of one decoded scene: evidence per object, consistency per relationship, graph warnings.

One instance per scene serves the stream and the final graph, so an object is measured once
and the streamed elements and the graph agree. Objects below ``min_evidence`` are dropped and
their relationships with them (in the separate relationship pass they are never offered to the
model); relationships below ``min_consistency`` are dropped; a relationship geometry cannot
judge keeps ``consistency`` null and is never dropped for it.

When the scan shows no walls (:mod:`room`), decoded walls, doors, windows and ceilings are
unsupported whatever their evidence (the scan's own surfaces may touch them: a box of ground
under an invented wall), and so is a floor when it shows no floor plane: that is the room a
model trained on rooms invents around a single object or an outdoor scene. The furniture it
invents there sits on real surfaces (a bush, a car, the parts of the one object scanned), so
its evidence is as good as in a room; a scan that is not a room therefore holds every other
object to the stricter ``non_room_min_evidence`` (a floor on the scan's floor plane excepted:
that surface is there). What these two rules drop is listed in the ``no_room_structure``
warning (labels and counts), so a reader sees what the scan's shape removed.
"""

from __future__ import annotations

import time
from collections import Counter
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.schemas.graph import MAX_WARNING_LABELS, GraphWarning, Relationship, SceneObject

from .box_fit import RoomShell, fit_box, is_fitted_label
from .evidence import ObjectEvidence, ScanCells, object_evidence
from .predicates import consistency
from .room import RoomStructure, room_structure

if TYPE_CHECKING:
    from graphwrit3r.model.preprocess.scene import PreparedScene

WALL_LABELS = frozenset({"wall", "door", "window", "ceiling"})
FLOOR_LABELS = frozenset({"floor"})
MOSTLY_UNSUPPORTED = 0.5  # share of decoded objects dropped above which the graph carries a warning
FLOOR_LAYER = 0.1  # height band about the room structure's floor whose samples give the floor's height


def box_of(obj: SceneObject) -> Box:
    return Box(tuple(map(float, obj.center)), tuple(map(float, obj.size)), float(obj.yaw))


class SceneGrounding:
    """Checks decoded elements of one scene against its scan (cells in the graph's frame)."""

    def __init__(
        self,
        cells: ScanCells,
        min_evidence: float | None = None,
        min_consistency: float | None = None,
        drop_objects: bool = True,
        non_room_min_evidence: float | None = None,
        fit_boxes: bool = False,
        wall_yaw: float | None = None,
    ) -> None:
        self.cells = cells
        self.fit_boxes = fit_boxes
        self.wall_yaw = wall_yaw  # the walls' direction in the cells' frame when known (the room check measures it otherwise)
        self.min_evidence = min_evidence if drop_objects else None
        self.min_consistency = min_consistency
        self.non_room_min_evidence = non_room_min_evidence
        self._evidence: dict[tuple, ObjectEvidence] = {}  # by id and box: the stream and the graph measure once
        self._kept: dict[int, SceneObject] = {}
        self._dropped: dict[int, tuple[str, str]] = {}  # id -> (label, why: "evidence" or "no_room")
        self.seconds = 0.0  # time spent grounding this scene (the benchmark reads it)
        self._structure: RoomStructure | None = None

    @classmethod
    def from_prepared(cls, scene: PreparedScene, **settings) -> SceneGrounding:
        """Grounding over the voxels the writer built, turned back into the input (graph) frame.

        The walls' direction the writer measured to align the scan is the room check's too: measuring
        it again on the cells was most of grounding's cost. A scan the writer left unturned (walls
        not aligned, or none found) is measured as before.
        """
        started = time.perf_counter()
        centers, counts = [], []
        for encoder_input in (scene.point, scene.splat):
            if encoder_input is None:
                continue
            n = len(encoder_input.grid_coord)
            members = encoder_input.sample_voxel
            counts.append(np.bincount(members[members >= 0], minlength=n)[:n] if members is not None else np.ones(n))
            centers.append(scene.wall_alignment.to_input(scene.grid.cell_centers(encoder_input.grid_coord)))
        alignment = scene.wall_alignment
        wall_yaw = None if alignment.is_identity else alignment.angle
        cells = ScanCells(np.concatenate(centers), np.concatenate(counts), scene.grid.cell_size)
        grounding = cls(cells, wall_yaw=wall_yaw, **settings)
        grounding.seconds += time.perf_counter() - started
        return grounding

    @classmethod
    def from_samples(
        cls, xyz: np.ndarray, cell_size: float = 0.025, **settings
    ) -> SceneGrounding:
        """Grounding over raw samples [N, 3] (metres), put on a grid of ``cell_size`` first."""
        xyz = np.asarray(xyz, np.float64).reshape(-1, 3)
        cells = np.floor(xyz / cell_size).astype(np.int64)
        unique, counts = np.unique(cells, axis=0, return_counts=True)
        return cls(ScanCells((unique + 0.5) * cell_size, counts, cell_size), **settings)

    def measure(self, obj: SceneObject) -> ObjectEvidence:
        key = (obj.id, obj.center, obj.size, obj.yaw)
        if key not in self._evidence:
            started = time.perf_counter()
            self._evidence[key] = object_evidence(box_of(obj), self.cells)
            self.seconds += time.perf_counter() - started
        return self._evidence[key]

    def object(self, obj: SceneObject) -> SceneObject | None:
        """``obj`` with its evidence, or None when the scan does not support it (it is dropped)."""
        measured = self.measure(obj)
        reason = self.drop_reason(obj)
        if reason is not None:
            self._dropped[obj.id] = (obj.label, reason)
            self._kept.pop(obj.id, None)
            return None
        grounded = obj.model_copy(update={"evidence": round(measured.evidence, 4), "evidence_detail": measured.detail()})
        if self.fit_boxes and is_fitted_label(obj.label):
            grounded = self._fitted(grounded)
        self._kept[obj.id] = grounded
        return grounded

    def _fitted(self, obj: SceneObject) -> SceneObject:
        """``obj`` with its box fitted to the scan (:mod:`box_fit`), against the shell and the objects kept so far.

        Its evidence stays that of the decoded box (what decided keeping it); ``evidence_detail``'s
        ``box_fit`` says whether the box was refitted (1) or kept as decoded (0).
        """
        started = time.perf_counter()
        kept = [o for o in self._kept.values() if o.id != obj.id]
        shell = RoomShell(self.floor_height(), tuple(box_of(o) for o in kept if not is_fitted_label(o.label)))
        others = [box_of(o) for o in kept if is_fitted_label(o.label)]
        box = fit_box(box_of(obj), self.cells, shell, others)
        detail = dict(obj.evidence_detail or {}) | {"box_fit": float(box is not None)}
        update: dict = {"evidence_detail": detail}
        if box is not None:
            update |= {"center": tuple(round(v, 4) for v in box.center), "size": tuple(round(max(v, 1e-3), 4) for v in box.size)}
        self.seconds += time.perf_counter() - started
        return obj.model_copy(update=update)

    def floor_height(self) -> float | None:
        """The height of the scan's floor surface (the middle of its samples), or a decoded floor's; None without either."""
        if self._scan_floor_height is not None:
            return self._scan_floor_height
        floors = [o for o in self._kept.values() if o.label.strip().lower() in FLOOR_LABELS]
        return float(np.median([o.center[2] for o in floors])) if floors else None

    @cached_property
    def _scan_floor_height(self) -> float | None:
        """The mean height of the samples in a band about the room structure's floor plane, measured once."""
        floor_z = self.structure.floor_z
        if floor_z is None:
            return None
        z = self.cells.centers[:, 2]
        band = np.abs(z - floor_z) <= FLOOR_LAYER / 2
        return float(np.average(z[band], weights=self.cells.counts[band])) if band.any() else floor_z

    def keeps(self, obj: SceneObject) -> bool:
        return self.drop_reason(obj) is None

    def drop_reason(self, obj: SceneObject) -> str | None:
        """None when ``obj`` is kept; "no_room" when the scan's shape rules it out, "evidence" when its support is too low."""
        if self.min_evidence is None:
            return None
        if self._shell_without_room(obj):
            return "no_room"
        evidence = self.measure(obj).evidence
        if evidence < self.min_evidence:
            return "evidence"
        if (
            self.non_room_min_evidence is not None
            and evidence < self.non_room_min_evidence
            and not self.structure.is_room
            and obj.label.strip().lower() not in FLOOR_LABELS  # a floor needs the floor plane, checked above
        ):
            return "no_room"
        return None

    @property
    def structure(self) -> RoomStructure:
        if self._structure is None:
            started = time.perf_counter()
            self._structure = room_structure(self.cells.centers, self.wall_yaw)
            self.seconds += time.perf_counter() - started
        return self._structure

    def _shell_without_room(self, obj: SceneObject) -> bool:
        """A wall-like object in a scan without walls, or a floor in one without a floor plane."""
        label = obj.label.strip().lower()
        return (label in WALL_LABELS and not self.structure.walls) or (label in FLOOR_LABELS and not self.structure.floor)

    def relationship(self, rel: Relationship) -> Relationship | None:
        """``rel`` with its consistency, or None when it names a dropped object or falls below ``min_consistency``."""
        if rel.subject in self._dropped or rel.object in self._dropped:
            return None
        subject, obj = self._kept.get(rel.subject), self._kept.get(rel.object)
        if subject is None or obj is None:
            return rel
        started = time.perf_counter()
        score = consistency(rel.predicate, box_of(subject), box_of(obj), self._floor_top())
        self.seconds += time.perf_counter() - started
        if score is not None and self.min_consistency is not None and score < self.min_consistency:
            return None
        return rel.model_copy(update={"consistency": None if score is None else round(score, 4)})

    def _floor_top(self) -> float | None:
        floors = [o for o in self._kept.values() if o.label == "floor"]
        return max(box_of(o).top for o in floors) if floors else None

    def ground(self, objects: list[SceneObject], relationships: list[Relationship]) -> tuple[list[SceneObject], list[Relationship]]:
        """The whole-graph form: kept objects with evidence, relationships with consistency."""
        kept = [g for o in objects if (g := self.object(o)) is not None]
        edges = [r for rel in relationships if (r := self.relationship(rel)) is not None]
        return kept, edges

    def warnings(self) -> list[GraphWarning]:
        """Graph-level warnings: the scan shows no room, or most decoded objects had no support in it."""
        out = []
        structure = self.structure
        if not structure.is_room:
            missing = " and ".join(name for name, found in (("floor plane", structure.floor), ("walls", structure.walls)) if not found)
            dropped = Counter(label for label, why in self._dropped.values() if why == "no_room")
            listed = ", ".join(f"{n} {label}" for label, n in sorted(dropped.items(), key=lambda kv: (-kv[1], kv[0])))
            out.append(
                GraphWarning(
                    code="no_room_structure",
                    message=(
                        f"the scan shows no {missing}: it may not be a room; "
                        + (f"dropped as a room the scan does not show: {listed}" if dropped else "no object was dropped for it")
                    )[:500],
                    dropped=dict(sorted(dropped.items())[:MAX_WARNING_LABELS]) or None,
                )
            )
        decoded = len(self._kept) + len(self._dropped)
        if decoded and len(self._dropped) > MOSTLY_UNSUPPORTED * decoded:
            out.append(
                GraphWarning(
                    code="mostly_unsupported",
                    message=f"{len(self._dropped)} of {decoded} decoded objects had too little support in the scan and were dropped",
                )
            )
        return out
