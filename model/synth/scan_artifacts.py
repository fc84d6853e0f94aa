"""Scan imperfections applied to a generated scene, so a model cannot read the room off the scan.

A clean generated room betrays its shell: the lowest point is the floor, nothing lies behind the
walls, every wall is scanned and every point belongs to a labelled object. Real scans have stray
points and outlier clusters, ghost layers from registration drift, points under the floor, the
next room or a corridor seen through an open door, walls and ceilings that were never scanned,
tops above the sensor's eye height left unseen, a slight gravity tilt and an arbitrary origin.
Each of those is one function here, at a strength that :class:`ScanArtifacts` names, applied to
both modalities; the ground-truth graph only moves with the whole scene (``offset``). Added
geometry belongs to no object (id -1), so it must not become one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from graphwrit3r.model.io.types import GaussianSplat, PointCloud, ReadReport
from graphwrit3r.schemas.graph import SceneGraph, SceneObject

from .observed_boxes import observed_graph

if TYPE_CHECKING:
    from .scene import SyntheticScene

STRAY_GROWTH_M = 1.0  # strays fill the scan's box grown by this much
POINT_SPACING_M = 0.06  # sample spacing of added surfaces (about the generator's 300 per m^2)
CORRIDOR_DEPTH_M = (1.0, 3.5)
CORRIDOR_EXTRA_WIDTH_M = (0.4, 2.5)
CORRIDOR_HEIGHT_M = (2.2, 2.8)
OPEN_LEAF_ANGLE = (math.radians(60), math.radians(110))


@dataclass(frozen=True)
class ScanArtifacts:
    """Strengths of each imperfection; the defaults leave a scene as it is."""

    stray_fraction: float = 0.0  # extra points, as a share of the scan, scattered in its grown box
    outlier_clusters: int = 0  # dense blobs of 20-200 points 0.5-3 m outside the room
    under_floor_points: int = 0  # points 5-50 cm below the floor
    ghost_fraction: float = 0.0  # share of the scan copied 2-5 cm off along one direction (drift)
    corridor_probability: float = 0.0  # per door: open it and scan a corridor or room behind it
    unscanned_walls: int = 0  # walls whose samples are all removed
    ceiling_keep: float = 1.0  # share of the ceiling that stays (one band of it)
    top_occlusion_height: float = 0.0  # > 0: upward faces above this height (m over the floor) unseen
    keep_fraction: float = 1.0  # random dropout of samples
    tilt_degrees: float = 0.0  # gravity tilt about a random horizontal axis through the room centre
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # moves scan and graph together

    @property
    def is_clean(self) -> bool:
        return self == ScanArtifacts()


def random_artifacts(rng: np.random.Generator, strength: float = 1.0, corridor_share: float = 0.5) -> ScanArtifacts:
    """The training distribution: each imperfection present in some scans, at a random level.

    ``strength`` scales probabilities and amounts (0: clean scans). ``corridor_share``: the share of
    scans (before ``strength``) whose doors open onto a corridor; the default draws the stream that
    generator v4 trained on."""
    s = float(np.clip(strength, 0.0, 1.0))

    def maybe(p: float) -> bool:
        return bool(rng.random() < p * s)

    tilt = float(rng.uniform(0.0, 1.5)) if maybe(0.3) else 0.0
    offset = tuple(float(v) for v in rng.uniform(-2.0, 2.0, 3)) if maybe(0.5) else (0.0, 0.0, 0.0)
    return ScanArtifacts(
        stray_fraction=float(rng.uniform(0.001, 0.01)) if maybe(0.6) else 0.0,
        outlier_clusters=int(rng.integers(1, 5)) if maybe(0.4) else 0,
        under_floor_points=int(rng.integers(10, 200)) if maybe(0.4) else 0,
        ghost_fraction=float(rng.uniform(0.02, 0.1)) if maybe(0.15) else 0.0,
        corridor_probability=float(rng.uniform(0.5, 1.0)) if maybe(corridor_share) else 0.0,
        unscanned_walls=int(rng.integers(1, 3)) if maybe(0.3) else 0,
        ceiling_keep=float(rng.uniform(0.0, 0.8)) if maybe(0.5) else 1.0,
        top_occlusion_height=float(rng.uniform(1.5, 1.9)) if maybe(0.5) else 0.0,
        keep_fraction=float(rng.uniform(0.4, 1.0)) if maybe(0.3) else 1.0,
        tilt_degrees=tilt,
        offset=offset,
    )


def artifacts_from_dict(values: dict) -> ScanArtifacts:
    """A :class:`ScanArtifacts` from JSON-able values (an unknown key is an error)."""
    known = {f.name for f in fields(ScanArtifacts)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown scan artifact fields: {unknown}")
    if "offset" in values:
        values = values | {"offset": tuple(float(v) for v in values["offset"])}
    return ScanArtifacts(**values)


# ------------------------------------------------------------------ rows of one modality


@dataclass
class _Rows:
    """One modality's samples as plain arrays; splat-only columns are None for a point cloud."""

    xyz: np.ndarray
    rgb: np.ndarray
    ids: np.ndarray
    normals: np.ndarray | None = None
    opacity: np.ndarray | None = None
    scale: np.ndarray | None = None
    quat: np.ndarray | None = None

    @property
    def is_splat(self) -> bool:
        return self.opacity is not None

    def take(self, keep: np.ndarray) -> _Rows:
        return _Rows(*(None if v is None else v[keep] for v in self._columns()))

    def _columns(self) -> tuple:
        return (self.xyz, self.rgb, self.ids, self.normals, self.opacity, self.scale, self.quat)

    def append(self, xyz: np.ndarray, normal: np.ndarray, rgb: np.ndarray, ids: np.ndarray,
               rng: np.random.Generator, blob: bool = False) -> _Rows:
        """These rows plus new samples on surfaces (``normal``) or, with ``blob``, faint blobs."""
        n = len(xyz)
        extra = {"xyz": xyz.astype(np.float32), "rgb": np.clip(rgb, 0, 1).astype(np.float32),
                 "ids": ids.astype(np.int32)}
        if self.normals is not None:
            extra["normals"] = normal.astype(np.float32)
        if self.is_splat:
            if blob:
                quat = rng.normal(size=(n, 4))
                extra["scale"] = rng.uniform(0.01, 0.06, (n, 3))
                extra["opacity"] = rng.uniform(0.05, 0.6, n)
            else:
                quat = _quat_z_to(normal)
                extra["scale"] = np.concatenate([rng.uniform(0.015, 0.035, (n, 2)), rng.uniform(0.001, 0.003, (n, 1))], 1)
                extra["opacity"] = np.clip(1.0 - rng.exponential(0.07, n), 0.01, 1.0)
            extra["quat"] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        names = ("xyz", "rgb", "ids", "normals", "opacity", "scale", "quat")
        joined = [None if old is None else np.concatenate([old, np.asarray(extra[k], old.dtype)])
                  for k, old in zip(names, self._columns(), strict=True)]
        return _Rows(*joined)


def _quat_z_to(normal: np.ndarray) -> np.ndarray:
    """(w, x, y, z) quaternions turning +z onto each unit ``normal`` (the half-way construction)."""
    n = np.asarray(normal, np.float64)
    q = np.stack([1.0 + n[:, 2], -n[:, 1], n[:, 0], np.zeros(len(n))], axis=1)
    flip = q[:, 0] < 1e-6  # normal = -z: any half turn about a horizontal axis
    q[flip] = (0.0, 1.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _rows_of_cloud(cloud: PointCloud, ids: np.ndarray) -> _Rows:
    return _Rows(cloud.xyz, cloud.rgb, ids, cloud.normals)


def _rows_of_splats(splats: GaussianSplat, ids: np.ndarray) -> _Rows:
    return _Rows(splats.xyz, splats.rgb, ids, None, splats.opacity, splats.scale, splats.quat)


def _report(n: int) -> ReadReport:
    return ReadReport(format="synth", count=n, kept=n)


# ------------------------------------------------------------------ the scene's geometry


@dataclass(frozen=True)
class _Shell:
    floor_z: float
    lo: np.ndarray  # [3] the clean scan's box
    hi: np.ndarray
    centre: np.ndarray  # [3]


def _shell(scene: SyntheticScene) -> _Shell:
    xyz = np.concatenate([r.xyz for r in _modalities(scene) if r is not None])
    floors = [o for o in scene.graph.objects if o.label == "floor"]
    floor_z = floors[0].center[2] + floors[0].size[2] / 2 if floors else float(xyz[:, 2].min())
    lo, hi = xyz.min(axis=0).astype(np.float64), xyz.max(axis=0).astype(np.float64)
    return _Shell(float(floor_z), lo, hi, (lo + hi) / 2)


def _modalities(scene: SyntheticScene) -> list[_Rows | None]:
    return [
        None if scene.point_cloud is None else _rows_of_cloud(scene.point_cloud, scene.point_object_ids),
        None if scene.gaussians is None else _rows_of_splats(scene.gaussians, scene.splat_object_ids),
    ]


def _object_ids(scene: SyntheticScene, label: str) -> list[int]:
    return [o.id for o in scene.graph.objects if o.label == label]


def _box_frame(obj: SceneObject) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre, x axis (along the object) and y axis (its front) in the plan."""
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    return np.asarray(obj.center, np.float64), np.array([c, s, 0.0]), np.array([-s, c, 0.0])


def _rectangle(origin: np.ndarray, u: np.ndarray, v: np.ndarray, rng: np.random.Generator,
               keep: float = 1.0) -> np.ndarray:
    """Random samples on the parallelogram origin + a u + b v (a, b in [0, 1]) at the scan's spacing."""
    area = float(np.linalg.norm(np.cross(u, v)))
    n = int(rng.poisson(max(area, 0.0) / POINT_SPACING_M**2 * keep))
    ab = rng.random((n, 2))
    return origin + ab[:, :1] * u + ab[:, 1:] * v


# ------------------------------------------------------------------ the imperfections


def _dropout(rows: _Rows, keep_fraction: float, rng: np.random.Generator) -> _Rows:
    return rows if keep_fraction >= 1.0 else rows.take(rng.random(len(rows.xyz)) < keep_fraction)


def _unscan_walls(rows: _Rows, wall_ids: list[int]) -> _Rows:
    return rows.take(~np.isin(rows.ids, wall_ids)) if wall_ids else rows


def _partial_ceiling(rows: _Rows, ceiling_ids: list[int], keep: float, axis: int, start: float,
                     shell: _Shell) -> _Rows:
    """Keep one band (``keep`` of the ceiling's extent along ``axis``, from ``start``) of the ceiling."""
    if keep >= 1.0 or not ceiling_ids:
        return rows
    on_ceiling = np.isin(rows.ids, ceiling_ids)
    span = shell.hi[axis] - shell.lo[axis]
    t = (rows.xyz[:, axis] - shell.lo[axis]) / max(span, 1e-6)
    inside_band = (t >= start) & (t <= start + keep)
    return rows.take(~on_ceiling | inside_band)


def _occlude_tops(rows: _Rows, height: float, shell: _Shell, structure_ids: list[int]) -> _Rows:
    """Upward-facing furniture tops above the sensor's eye height are not seen."""
    if height <= 0:
        return rows
    # splats: the flat axis (smallest scale) of the rotation is the normal
    up = (rows.normals[:, 2] if rows.normals is not None else _splat_normal_z(rows)) > 0.8
    high = rows.xyz[:, 2] > shell.floor_z + height
    hidden = up & high & ~np.isin(rows.ids, structure_ids)
    return rows.take(~hidden)


def _splat_normal_z(rows: _Rows) -> np.ndarray:
    """|z| of each splat's thinnest axis: the z row of its rotation matrix, at the smallest scale."""
    w, x, y, z = (rows.quat[:, i].astype(np.float64) for i in range(4))
    z_row = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)
    thin = np.argmin(rows.scale, axis=1)
    return np.abs(z_row[np.arange(len(thin)), thin])


def _ghost(rows: _Rows, fraction: float, rng: np.random.Generator) -> _Rows:
    """A drifted copy of one region (a registration ghost), 2-5 cm off in one direction."""
    if fraction <= 0 or not len(rows.xyz):
        return rows
    centre = rows.xyz[rng.integers(len(rows.xyz))]
    distance = np.linalg.norm(rows.xyz - centre, axis=1)
    chosen = np.argsort(distance)[: int(fraction * len(rows.xyz))]
    shift = rng.normal(size=3)
    shift *= rng.uniform(0.02, 0.05) / np.linalg.norm(shift)
    copy = rows.take(chosen)
    normals = copy.normals if copy.normals is not None else np.tile([0.0, 0.0, 1.0], (len(chosen), 1))
    added = rows.append(copy.xyz + shift, normals, copy.rgb, copy.ids, rng)
    if rows.is_splat:  # the ghost keeps the original splats' shapes
        n = len(rows.xyz)
        added.quat[n:], added.scale[n:], added.opacity[n:] = copy.quat, copy.scale, copy.opacity * 0.8
    return added


def _strays(rows: _Rows, fraction: float, shell: _Shell, rng: np.random.Generator) -> _Rows:
    n = int(round(fraction * len(rows.xyz)))
    if n <= 0:
        return rows
    lo, hi = shell.lo - STRAY_GROWTH_M, shell.hi + STRAY_GROWTH_M
    xyz = rng.uniform(lo, hi, (n, 3))
    return rows.append(xyz, _random_normals(n, rng), rng.random((n, 3)), np.full(n, -1), rng, blob=True)


def _outlier_clusters(rows: _Rows, count: int, shell: _Shell, rng: np.random.Generator) -> _Rows:
    for _ in range(count):
        side = rng.normal(size=2)
        side /= np.linalg.norm(side)
        half = (shell.hi - shell.lo)[:2] / 2
        reach = float(np.abs(side) @ half) + rng.uniform(0.5, 3.0)
        centre = np.array([*(shell.centre[:2] + side * reach), shell.floor_z + rng.uniform(0.0, 2.5)])
        n = int(rng.integers(20, 200))
        xyz = centre + rng.normal(0.0, rng.uniform(0.05, 0.3), (n, 3))
        rgb = np.clip(rng.random(3) + rng.normal(0, 0.05, (n, 3)), 0, 1)
        rows = rows.append(xyz, _random_normals(n, rng), rgb, np.full(n, -1), rng, blob=True)
    return rows


def _under_floor(rows: _Rows, count: int, shell: _Shell, rng: np.random.Generator) -> _Rows:
    if count <= 0:
        return rows
    xy = rng.uniform(shell.lo[:2], shell.hi[:2], (count, 2))
    z = shell.floor_z - rng.uniform(0.05, 0.5, (count, 1))
    rgb = np.clip(rng.uniform(0.2, 0.6) + rng.normal(0, 0.05, (count, 3)), 0, 1)
    return rows.append(np.concatenate([xy, z], 1), _random_normals(count, rng), rgb, np.full(count, -1), rng,
                       blob=True)


def _random_normals(n: int, rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@dataclass(frozen=True)
class _Opening:
    """How one door stands open and what lies behind it: drawn once, so both scans show one world."""

    hinge_side: float  # +1 or -1: which jamb the leaf turns on
    angle: float  # of the leaf from the closed position (radians)
    reach: float  # depth of the space behind (m)
    half: float  # half its width (m)
    tall: float  # its height (m)
    floor_dz: float  # its floor against the room's (m)
    keep: float  # share of its surfaces the scan saw


def _draw_opening(door: SceneObject, rng: np.random.Generator) -> _Opening:
    return _Opening(
        hinge_side=1.0 if rng.random() < 0.5 else -1.0,
        angle=float(rng.uniform(*OPEN_LEAF_ANGLE)),
        reach=float(rng.uniform(*CORRIDOR_DEPTH_M)),
        half=door.size[0] / 2 + float(rng.uniform(*CORRIDOR_EXTRA_WIDTH_M)) / 2,
        tall=float(rng.uniform(*CORRIDOR_HEIGHT_M)),
        floor_dz=float(rng.normal(0.0, 0.01)),
        keep=float(rng.uniform(0.3, 1.0)),
    )


def _corridor(rows: _Rows, door: SceneObject, shell: _Shell, rng: np.random.Generator,
              opening: _Opening | None = None) -> _Rows:
    """Open ``door`` and scan part of the space behind it: its leaf swung into the room, and the
    floor, side walls and far wall of a corridor or room beyond.

    ``opening``: how the door stands open; None draws it here, between the samples, as generator
    v4 did (so each modality of a scene opened the door its own way)."""
    centre, along, front = _box_frame(door)
    width, depth, height = door.size
    bottom = centre[2] - height / 2
    in_leaf = rows.ids == door.id
    rows = rows.take(~in_leaf)
    # the open leaf: hinged at one jamb, turned into the room
    hinge_side = opening.hinge_side if opening else (1.0 if rng.random() < 0.5 else -1.0)
    hinge = centre + hinge_side * along * width / 2 + front * depth / 2
    angle = opening.angle if opening else float(rng.uniform(*OPEN_LEAF_ANGLE))
    leaf_dir = -hinge_side * (math.cos(angle) * along) + math.sin(angle) * front
    hinge[2] = bottom
    leaf = _rectangle(hinge, leaf_dir * width, np.array([0.0, 0.0, height]), rng, keep=0.8)
    leaf_normal = np.cross(leaf_dir, [0.0, 0.0, 1.0])
    leaf_rgb = np.clip(rng.uniform(0.3, 0.8, 3) + rng.normal(0, 0.03, (len(leaf), 3)), 0, 1)
    rows = rows.append(leaf, np.tile(leaf_normal, (len(leaf), 1)), leaf_rgb, np.full(len(leaf), door.id), rng)
    # the space behind: starts at the wall's outer face, wider than the door, seen partly
    if opening is None:
        reach = float(rng.uniform(*CORRIDOR_DEPTH_M))
        half = width / 2 + float(rng.uniform(*CORRIDOR_EXTRA_WIDTH_M)) / 2
        tall = float(rng.uniform(*CORRIDOR_HEIGHT_M))
        floor_dz = float(rng.normal(0.0, 0.01))
    else:
        reach, half, tall, floor_dz = opening.reach, opening.half, opening.tall, opening.floor_dz
    start = centre - front * depth / 2
    start[2] = shell.floor_z + floor_dz
    corner = start - along * half
    keep = opening.keep if opening else float(rng.uniform(0.3, 1.0))
    up = np.array([0.0, 0.0, tall])
    surfaces = [
        (_rectangle(corner, along * 2 * half, -front * reach, rng, keep), np.array([0.0, 0.0, 1.0])),  # floor
        (_rectangle(corner, -front * reach, up, rng, keep), along),  # side wall
        (_rectangle(corner + along * 2 * half, -front * reach, up, rng, keep), -along),  # other side
        (_rectangle(corner - front * reach, along * 2 * half, up, rng, keep), front),  # far wall
    ]
    for xyz, normal in surfaces:
        if len(xyz):
            base = rng.uniform(0.3, 0.9, 3)
            rgb = np.clip(base + rng.normal(0, 0.04, (len(xyz), 3)), 0, 1)
            rows = rows.append(xyz + rng.normal(0, 0.005, xyz.shape), np.tile(normal, (len(xyz), 1)), rgb,
                               np.full(len(xyz), -1), rng)
    return rows


def _tilt(rows: _Rows, axis: np.ndarray, angle: float, pivot: np.ndarray) -> _Rows:
    if angle == 0.0:
        return rows
    turn = _axis_angle_matrix(axis, angle)
    out = replace(rows, xyz=((rows.xyz - pivot) @ turn.T + pivot).astype(np.float32))
    if rows.normals is not None:
        out.normals = (rows.normals @ turn.T).astype(np.float32)
    if rows.is_splat:
        out.quat = _quat_mul(_matrix_quat(axis, angle), rows.quat).astype(np.float32)
    return out


def _axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return np.array([[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
                     [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
                     [t * x * z - s * y, t * y * z + s * x, t * z * z + c]])


def _matrix_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), *(np.asarray(axis) * math.sin(angle / 2))])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (x) b for one quaternion ``a`` and rows ``b`` (w first)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = (b[:, i] for i in range(4))
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=1)


def scene_observed_graph(scene: SyntheticScene) -> SceneGraph:
    """The graph of a scan without imperfections, its boxes measured on both modalities' samples."""
    samples = [(m.xyz, ids) for m, ids in ((scene.point_cloud, scene.point_object_ids),
                                           (scene.gaussians, scene.splat_object_ids)) if m is not None]
    return observed_graph(scene.graph, samples)


def _shifted_graph(graph: SceneGraph, offset: np.ndarray) -> SceneGraph:
    if not offset.any():
        return graph
    objects = [o.model_copy(update={"center": tuple(round(float(c + d), 4) for c, d in zip(o.center, offset,
                                                                                          strict=True))})
               for o in graph.objects]
    return graph.model_copy(update={"objects": objects})


def apply_artifacts(scene: SyntheticScene, artifacts: ScanArtifacts, rng: np.random.Generator,
                    observed_boxes: bool = False, shared_openings: bool = False) -> SyntheticScene:
    """``scene`` with the imperfections of ``artifacts`` in both modalities (deterministic per ``rng``).

    ``observed_boxes``: measure the graph's boxes on the imperfect scan, before the tilt (the
    ``observed`` box convention, ``observed_boxes.py``). ``shared_openings``: each opened door stands
    open one way, with one space behind it, in both modalities; off (generator v4), the point cloud
    and the splats each draw their own, and an observed door box spans both leaves, one of which a
    single-modality scan never shows."""
    if artifacts.is_clean:
        return replace(scene, graph=scene_observed_graph(scene)) if observed_boxes else scene
    shell = _shell(scene)
    walls = _object_ids(scene, "wall")
    unscanned = list(rng.choice(walls, size=min(artifacts.unscanned_walls, max(len(walls) - 2, 0)),
                                replace=False)) if walls else []
    structure = walls + _object_ids(scene, "floor") + _object_ids(scene, "ceiling")
    doors = [o for o in scene.graph.objects if o.label == "door" and rng.random() < artifacts.corridor_probability]
    openings: list[_Opening | None] = [_draw_opening(d, rng) if shared_openings else None for d in doors]
    band_axis, band_start = int(rng.integers(2)), float(rng.uniform(0.0, 1.0 - artifacts.ceiling_keep))
    tilt_axis = np.array([*rng.normal(size=2), 0.0])
    tilt_axis /= max(np.linalg.norm(tilt_axis), 1e-9)
    tilt = math.radians(artifacts.tilt_degrees)
    offset = np.asarray(artifacts.offset, np.float64)
    out: list[_Rows | None] = []
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    for rows in _modalities(scene):
        if rows is None:
            out.append(None)
            continue
        rows = _dropout(rows, artifacts.keep_fraction, rng)
        rows = _unscan_walls(rows, unscanned)
        rows = _partial_ceiling(rows, _object_ids(scene, "ceiling"), artifacts.ceiling_keep, band_axis, band_start,
                                shell)
        rows = _occlude_tops(rows, artifacts.top_occlusion_height, shell, structure)
        for door, opening in zip(doors, openings, strict=True):
            rows = _corridor(rows, door, shell, rng, opening)
        rows = _ghost(rows, artifacts.ghost_fraction, rng)
        rows = _strays(rows, artifacts.stray_fraction, shell, rng)
        rows = _outlier_clusters(rows, artifacts.outlier_clusters, shell, rng)
        rows = _under_floor(rows, artifacts.under_floor_points, shell, rng)
        seen.append((rows.xyz, rows.ids))
        rows = _tilt(rows, tilt_axis, tilt, shell.centre)
        order = rng.permutation(len(rows.xyz))  # scans are not ordered by what was added
        rows = rows.take(order)
        rows.xyz = (rows.xyz + offset).astype(np.float32)
        out.append(rows)
    cloud_rows, splat_rows = out
    cloud = None if cloud_rows is None else PointCloud(xyz=cloud_rows.xyz, rgb=cloud_rows.rgb, normals=cloud_rows.normals,
                                                       report=_report(len(cloud_rows.xyz)))
    splats = None if splat_rows is None else GaussianSplat(
        xyz=splat_rows.xyz, rgb=splat_rows.rgb, opacity=splat_rows.opacity.astype(np.float32),
        scale=splat_rows.scale.astype(np.float32), quat=splat_rows.quat.astype(np.float32),
        report=_report(len(splat_rows.xyz)))
    graph = observed_graph(scene.graph, seen) if observed_boxes else scene.graph
    return replace(
        scene, graph=_shifted_graph(graph, offset), point_cloud=cloud, gaussians=splats,
        point_object_ids=np.zeros(0, np.int32) if cloud_rows is None else cloud_rows.ids.astype(np.int32),
        splat_object_ids=np.zeros(0, np.int32) if splat_rows is None else splat_rows.ids.astype(np.int32),
    )


__all__ = ["ScanArtifacts", "apply_artifacts", "artifacts_from_dict", "random_artifacts", "scene_observed_graph"]
