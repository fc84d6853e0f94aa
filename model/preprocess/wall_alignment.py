"""Wall alignment: turn a scan about z so that its walls run along x and y, and turn the boxes back.

The model reads axis-aligned rooms far better than turned ones. On the held-out synthetic rooms,
one bundled model scored F1@0.25 0.58 on the axis-aligned rooms against 0.30 on the turned ones,
whose walls came out a few degrees off. Most rooms are Manhattan, so their wall direction can be measured from
the scan itself. The writer measures it, turns the scan by it before encoding and turns the decoded
boxes back, so graphs stay in the input frame.

The direction is the angle (modulo 90 degrees) at which the scan's plan projects onto the sharpest
histograms along both axes: walls then fall into single bins. It is searched coarse to fine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.schemas import GivenObject, SceneObject, wrap_yaw

QUARTER_TURN = math.pi / 2
MIN_PEAK_RATIO = 1.5  # the best angle's score over the median score; below it the scan has no clear walls
MIN_POINTS = 64
MIN_SPLAT_OPACITY = 0.5  # splats fainter than this are left out of the measurement: floaters are mostly faint
OUTLIER_MARGIN_M = 1.0  # kept beyond the 0.5th/99.5th percentiles of the plan
MAX_PLAN_EXTENT_M = 500.0  # wider than this (after trimming outliers) is no room; histograms would get huge
# (half-width of the searched window in degrees, step in degrees, histogram bin in metres), coarse to fine
SEARCH_STAGES: tuple[tuple[float, float, float], ...] = ((45.0, 0.5, 0.05), (1.0, 0.05, 0.02), (0.1, 0.01, 0.01))
# The coarse stage (180 angles, 5 cm bins) reads every k-th plan point, at most this many: each wall
# of a room still fills its 5 cm bin with hundreds of points, so the peak within a degree is as
# clear as with all of them, and the fine stages, which set the answer, read the whole sample.
COARSE_POINTS = 8_000


@dataclass(frozen=True)
class WallAlignment:
    """A turn about the vertical axis through ``pivot`` (metres, input frame) by ``-angle``.

    ``angle`` (radians, in [-pi/4, pi/4)) is the walls' direction in the input frame; 0 leaves
    the scan as it is.
    """

    angle: float = 0.0
    pivot: tuple[float, float] = (0.0, 0.0)

    @property
    def is_identity(self) -> bool:
        return self.angle == 0.0

    def to_aligned(self, xyz: np.ndarray) -> np.ndarray:
        """Input-frame positions [N, 3] in the aligned frame."""
        return xyz if self.is_identity else turn_about_z(xyz, -self.angle, self.pivot)

    def to_input(self, xyz: np.ndarray) -> np.ndarray:
        """Aligned-frame positions [N, 3] back in the input frame."""
        return xyz if self.is_identity else turn_about_z(xyz, self.angle, self.pivot)

    def object_to_input(self, obj: SceneObject) -> SceneObject:
        """A box decoded in the aligned frame, in the input frame."""
        return self._turned_box(obj, self.angle)

    def given_to_aligned(self, obj: GivenObject) -> GivenObject:
        """A user's box (relation-only mode, input frame), in the aligned frame the model reads."""
        return self._turned_box(obj, -self.angle)

    def _turned_box(self, obj: SceneObject | GivenObject, angle: float):
        """``obj`` with its centre turned by ``angle`` about the pivot and its yaw turned with it."""
        if self.is_identity:
            return obj
        center = turn_about_z(np.asarray([obj.center], np.float64), angle, self.pivot)[0]
        return obj.model_copy(update={"center": tuple(float(v) for v in center), "yaw": wrap_yaw(obj.yaw + angle)})

    def point_cloud(self, cloud: PointCloud) -> PointCloud:
        if self.is_identity:
            return cloud
        normals = None if cloud.normals is None else turn_about_z(cloud.normals, -self.angle)
        return replace(cloud, xyz=self.to_aligned(cloud.xyz), normals=normals)

    def gaussians(self, splats: GaussianSplat) -> GaussianSplat:
        """Splats turned as rigid bodies: centres move and every orientation turns with them."""
        if self.is_identity:
            return splats
        return replace(splats, xyz=self.to_aligned(splats.xyz), quat=turn_quaternions(splats.quat, -self.angle))


def wrap_quarter_turn(angle: float) -> float:
    """``angle`` modulo a quarter turn, in [-pi/4, pi/4): a Manhattan room looks the same every 90 degrees."""
    return (angle + QUARTER_TURN / 2) % QUARTER_TURN - QUARTER_TURN / 2


def turn_about_z(xyz: np.ndarray, angle: float, pivot: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Rows [N, 3] turned by ``angle`` about the vertical axis through ``pivot`` (float64 math, input dtype)."""
    xyz = np.asarray(xyz)
    c, s = math.cos(angle), math.sin(angle)
    x = xyz[:, 0].astype(np.float64) - pivot[0]
    y = xyz[:, 1].astype(np.float64) - pivot[1]
    out = np.array(xyz, copy=True)
    out[:, 0] = c * x - s * y + pivot[0]
    out[:, 1] = s * x + c * y + pivot[1]
    return out


def turn_quaternions(quat: np.ndarray, angle: float) -> np.ndarray:
    """``r * q`` for ``r`` the turn by ``angle`` about +z; quaternions are w-first."""
    rw, rz = math.cos(angle / 2), math.sin(angle / 2)
    q = np.asarray(quat)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([rw * w - rz * z, rw * x - rz * y, rw * y + rz * x, rw * z + rz * w], axis=1).astype(q.dtype)


def _histogram_scores(xy: np.ndarray, angles: np.ndarray, bin_size: float) -> np.ndarray:
    """Sum of squared bin counts of the projections on both turned axes, per angle.

    One angle at a time, in float32 into reused buffers: a batch of angles as one matrix product
    is slower (a two-column product, and arrays that leave the cache)."""
    x, y = (np.ascontiguousarray(xy[:, i], np.float32) for i in (0, 1))
    along, scratch = np.empty_like(x), np.empty_like(x)
    scores = np.empty(len(angles))
    for i, angle in enumerate(angles):
        c, s = np.float32(math.cos(angle)), np.float32(math.sin(angle))
        total = 0.0
        for a, b, sign in ((x, y, 1), (y, x, -1)):  # x' = x c + y s, y' = y c - x s
            np.multiply(a, c, out=along)
            np.multiply(b, sign * s, out=scratch)
            along += scratch
            along -= along.min()
            along *= np.float32(1.0 / bin_size)
            counts = np.bincount(along.astype(np.int32))
            total += float(np.dot(counts, counts))
        scores[i] = total
    return scores


def plan_sample(xyz: np.ndarray, max_points: int = 40_000, seed: int = 0) -> np.ndarray:
    """At most ``max_points`` finite rows of the scan's plan (x, y) as float64; subsampled first, so
    a scan of millions of points costs no full pass."""
    xyz = np.asarray(xyz)
    if len(xyz) > max_points:
        xyz = xyz[np.sort(np.random.default_rng(seed).choice(len(xyz), max_points, replace=False))]
    xy = xyz[:, :2].astype(np.float64)
    return xy[np.isfinite(xy).all(axis=1)]


def estimate_wall_yaw(xyz: np.ndarray, *, max_points: int = 40_000, seed: int = 0) -> float:
    """The walls' direction in radians, in [-pi/4, pi/4); 0.0 when the plan shows no clear walls."""
    return _wall_yaw(plan_sample(xyz, max_points, seed))


def _wall_yaw(xy: np.ndarray) -> float:
    if len(xy) < MIN_POINTS:
        return 0.0
    # a few far outliers must not stretch the histograms; walls lie at the plan's edges, so keep a margin
    lo, hi = np.percentile(xy, [0.5, 99.5], axis=0) + np.array([[-OUTLIER_MARGIN_M], [OUTLIER_MARGIN_M]])
    xy = xy[((xy >= lo) & (xy <= hi)).all(axis=1)]
    if len(xy) < MIN_POINTS or float((hi - lo).max()) > MAX_PLAN_EXTENT_M:
        return 0.0
    xy = xy - xy.mean(axis=0)
    best = 0.0
    for stage, (half_width, step, bin_size) in enumerate(SEARCH_STAGES):
        offsets = np.deg2rad(np.arange(-half_width, half_width, step) if stage == 0 else np.arange(-half_width, half_width + step / 2, step))
        angles = best + offsets
        scores = _histogram_scores(xy[:: -(-len(xy) // COARSE_POINTS)] if stage == 0 else xy, angles, bin_size)
        if stage == 0 and scores.max() < MIN_PEAK_RATIO * float(np.median(scores)):
            return 0.0
        best = float(angles[int(np.argmax(scores))])
    return wrap_quarter_turn(best)


def scan_wall_alignment(point_cloud: PointCloud | None, gaussians: GaussianSplat | None, seed: int = 0) -> WallAlignment:
    """The alignment measured on the point cloud, or on the opaque splat centres when there is none.

    Any pivot turns back exactly; the sample's centre keeps the turned scan where the scan was.
    """
    if point_cloud is not None:
        xyz = point_cloud.xyz
    elif gaussians is not None:
        xyz = gaussians.xyz[np.asarray(gaussians.opacity) >= MIN_SPLAT_OPACITY]
    else:
        return WallAlignment()
    xy = plan_sample(xyz, seed=seed)
    angle = _wall_yaw(xy)
    if angle == 0.0:
        return WallAlignment()
    center = xy.mean(axis=0)
    return WallAlignment(angle=angle, pivot=(float(center[0]), float(center[1])))
