"""Gravity: which way is up in a scan, and the turn that puts it along +z.

Why: the model reads z-up rooms with the floor below; most Gaussian-splat captures come in a
camera (COLMAP) frame with y down, mesh tools often write y up, and a handheld scan is often
tilted by a degree or two. ``up_axis`` says which: ``z`` (the file is z-up, used as is), ``y``
or ``-y`` (an exact quarter turn), or ``auto``: the direction is measured from the scan.

How ``auto`` measures it: surface normals from local PCA of a sample of the points; the three
dominant orthogonal normal directions (floor/ceiling and the two wall directions of a Manhattan
room, found by voting on the sphere); then which of them is vertical. Extents and mass skews
cannot tell a floor from a wall in every room (a hallway or a bathroom is narrower than it is
tall, an unscanned wall or a corridor skews the mass sideways), and a wrong vertical costs every
box, so the decision is conservative and only ever picks the file's z or its y (the axes files are
written with):

* the file's y is up when the file's z spans more than a storey (``KEEP_Z_MAX_M``) and y spans a
  room's height (at most ``MAX_ROOM_HEIGHT_M``);
* or, when both could be a room's height, when y spans ``MIN_ROOM_HEIGHT_M`` to
  ``MAX_ROOM_HEIGHT_M`` with its mass clearly at one end (``Y_SKEW``) and z's mass spread evenly
  (``Z_EVEN_SKEW``, at most a third of y's): furniture stands on the floor, so along gravity the
  mass lies low; in generated z-up rooms with scan artifacts it lies low along z by 0.046 or more
  (``bench/eval_up_axis.py``), so a z-up room needs an even z and a strongly skewed y to turn;
* or, when both could be a room's height, when the furniture alone (the points inside the floor,
  ceiling and wall planes of all three axes, which scan artifacts do not move) lies clearly more at
  one end of y than of z (``FURNITURE_LEAD``), each axis scored down by how far its extent is from
  a storey's height (``STOREY_HEIGHT_M``, ``HEIGHT_PENALTY``): a room as deep as it is tall, or one
  with an unscanned wall, skews the mass of all points along a horizontal axis, its furniture much
  less so;
* otherwise the file's z is kept (up to a levelled tilt, never flipped), also for scans that show
  no room (too few flat surfaces, an object, outdoor ground), where the file's frame is kept.

The y sign puts the furniture low (else all the mass; floor and furniture sit at the bottom,
ceilings are often unscanned), y down when the mass says nothing (camera frames). A y-up or y-down
room that none of these rules tells from a z-up one is kept as it is (the ``z`` behaviour): pass
``up_axis`` explicitly for those. The result is a quarter
turn about the origin (exact, for y-up / y-down files) followed by the small turn that levels the
floor about the scan's centre; tilts below ``MIN_TILT_DEG`` are left alone, so an untilted z-up
room stays exactly as it was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from graphwrit3r.model.io.types import GaussianSplat, PointCloud
from graphwrit3r.schemas.options import UpAxis

from .rigid import RigidTransform

MAX_SAMPLE = 20_000
# Normals are measured at a fixed stride of at most this many sample points, each from its
# neighbours among the whole sample (so a normal is as good as before): the vote reads
# ``MAX_VOTERS`` of them and the refinement averages thousands per direction, more add nothing
# but time (the neighbour search and the per-point PCA were most of ``auto``'s cost).
MAX_NORMAL_POINTS = 6_000
NEIGHBOURS = 12
PLANAR_RATIO = 0.05  # smallest / middle PCA eigenvalue of a point on a flat surface
MIN_PLANAR_POINTS = 200
CONE_DEG = 6.0  # a normal this close to a direction votes for it
VOTE_DIRECTIONS = 2_000  # a hemisphere of directions, about 2.5 degrees apart
MAX_VOTERS = 4_000  # the vote only finds the peaks; refining them uses every normal
TRIM_PERCENT = 1.0  # extents between the 1st and 99th percentiles: strays do not stretch them
INNER_MARGIN_M = 0.15  # the inner-mass skew leaves out the planes at both ends
KEEP_Z_MAX_M = 4.0  # the file's z is kept when it spans at most this (one storey, strays included)
MAX_ROOM_HEIGHT_M = 3.5  # the file's y can only be up when it spans at most this
MIN_ROOM_HEIGHT_M = 2.2  # ...and, when z could be a storey too, at least this
Y_SKEW = 0.10  # ...with its mass at least this far towards one end (extent units)
Z_EVEN_SKEW = 0.03  # ...and z's mass at most this far from its middle (and at most a third of y's)
Z_EVEN_RATIO = 3.0
SIGN_SKEW = 0.02  # below this the skew says nothing about which end is the floor
FURNITURE_MARGIN_M = 0.2  # furniture: the points this far inside every end plane (floor, ceiling, walls)
MIN_FURNITURE_POINTS = 100
FURNITURE_LEAD = 0.03  # y wins on furniture when its skew beats z's by this much (extent units)...
HEIGHT_PENALTY = 0.3  # ...after each loses this much per metre of extent outside a storey's height
STOREY_HEIGHT_M = (2.2, 3.2)
MIN_TILT_DEG = 0.5
MAX_TILT_DEG = 5.0  # a scan tilted more than this is not levelled (a wall a few degrees off a file axis is no tilt)
MIN_SPLAT_OPACITY = 0.5
# where a sign cannot be measured on the file's y: y down (camera frames)
Y_SIGN_PRIOR = -1.0

FILE_UP: dict[UpAxis, np.ndarray] = {
    UpAxis.Z: np.array([0.0, 0.0, 1.0]),
    UpAxis.Y: np.array([0.0, 1.0, 0.0]),
    UpAxis.NEG_Y: np.array([0.0, -1.0, 0.0]),
}


@dataclass(frozen=True)
class UpEstimate:
    """The measured up direction (unit, file frame) and the evidence for it."""

    up: np.ndarray
    axes: np.ndarray  # [3, 3] rows: the dominant orthogonal normal directions
    extents: np.ndarray  # [3] trimmed extent along each axis (m)
    skews: np.ndarray  # [3] mass skew along each axis (negative: the mass lies at the low end)
    chosen: int  # which row of ``axes`` is up
    furniture_skews: np.ndarray  # [3] the same skew of the furniture alone (0 where there is too little)


def scan_gravity(point_cloud: PointCloud | None, gaussians: GaussianSplat | None, up_axis: UpAxis, seed: int = 0) -> RigidTransform:
    """The transform from the file's frame to the gravity-aligned frame the model reads (z up)."""
    up_axis = UpAxis(up_axis)
    if up_axis is UpAxis.Z:
        return RigidTransform()
    if up_axis is not UpAxis.AUTO:
        return RigidTransform(turn_to_z(FILE_UP[up_axis]))
    xyz = _sample(point_cloud, gaussians, seed)
    estimate = estimate_up(xyz) if xyz is not None else None
    if estimate is None:
        return RigidTransform()
    return leveling(estimate.up, xyz.mean(axis=0))


def leveling(up: np.ndarray, pivot: np.ndarray) -> RigidTransform:
    """A quarter turn (about the origin) taking the nearest coordinate axis to +z, then the small
    turn (about ``pivot``) taking ``up`` exactly to +z when it is between the tilt limits."""
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    axis = int(np.argmax(np.abs(up)))
    nearest = np.zeros(3)
    nearest[axis] = math.copysign(1.0, up[axis])
    coarse = RigidTransform(turn_to_z(nearest))
    turned_up = coarse.rotation @ up
    tilt = math.degrees(math.acos(float(np.clip(turned_up[2], -1.0, 1.0))))
    if not MIN_TILT_DEG <= tilt <= MAX_TILT_DEG:
        return coarse
    return coarse.then(RigidTransform.about(turn_to_z(turned_up), coarse.points(np.asarray([pivot]))[0]))


def turn_to_z(up: np.ndarray) -> np.ndarray:
    """The smallest rotation taking the unit vector ``up`` to +z (a half turn about x for -z)."""
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    axis = np.cross(up, [0.0, 0.0, 1.0])
    s, c = float(np.linalg.norm(axis)), float(up[2])
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * skew + (1 - c) * skew @ skew


def estimate_up(xyz: np.ndarray) -> UpEstimate | None:
    """Up from a sample of scan positions [N, 3]; None when the scan shows too few flat surfaces
    or no axis is clearly the vertical (the file's frame is then kept)."""
    normals = planar_normals(xyz)
    if normals is None:
        return None
    axes = manhattan_axes(normals)
    extents = np.empty(3)
    skews = np.empty(3)
    for i, axis in enumerate(axes):
        extents[i], skews[i] = _extent_and_skew(xyz @ axis)
    furniture = furniture_skews(xyz @ axes.T)
    chosen = _vertical_axis(axes, extents, skews, furniture)
    if chosen is None:
        return None
    file_z = int(np.argmax(np.abs(axes[:, 2])))
    if chosen == file_z:
        sign = math.copysign(1.0, axes[chosen, 2])  # the file's +z, never flipped
    elif abs(furniture[chosen]) >= SIGN_SKEW:
        sign = _mass_low_sign(axes[chosen], furniture[chosen])
    else:
        sign = _mass_low_sign(axes[chosen], skews[chosen])
    return UpEstimate(sign * axes[chosen], axes, extents, skews, chosen, furniture)


def planar_normals(xyz: np.ndarray, max_points: int = MAX_NORMAL_POINTS) -> np.ndarray | None:
    """Unit normals [M, 3] (unsigned) of the sample points that lie on flat surfaces, measured at
    every k-th point (at most ``max_points``) from its neighbours among all of ``xyz``."""
    if len(xyz) < max(MIN_PLANAR_POINTS, NEIGHBOURS):
        return None
    stride = -(-len(xyz) // max_points)
    _, idx = cKDTree(xyz).query(xyz[::stride], k=NEIGHBOURS)
    neighbours = xyz[idx]
    neighbours -= neighbours.mean(axis=1, keepdims=True)
    values, vectors = np.linalg.eigh(neighbours.transpose(0, 2, 1) @ neighbours)
    flat = values[:, 0] < PLANAR_RATIO * np.maximum(values[:, 1], 1e-18)
    # the share of flat points decides, as when every point had a normal
    if flat.sum() * stride < MIN_PLANAR_POINTS:
        return None
    return vectors[flat, :, 0]


def manhattan_axes(normals: np.ndarray) -> np.ndarray:
    """Rows: the most common normal direction, the most common one orthogonal to it, and their cross product."""
    directions = _hemisphere(VOTE_DIRECTIONS)
    votes = _cone_votes(normals[:: max(1, len(normals) // MAX_VOTERS)], directions)
    first = _refined(normals, directions[int(np.argmax(votes))])
    orthogonal = np.abs(directions @ first) < math.sin(math.radians(CONE_DEG))
    if orthogonal.any() and votes[orthogonal].max() > 0:
        second = _refined(normals, directions[orthogonal][int(np.argmax(votes[orthogonal]))])
    else:
        second = np.cross(first, [1.0, 0.0, 0.0] if abs(first[0]) < 0.9 else [0.0, 1.0, 0.0])
    second = second - (second @ first) * first
    second /= np.linalg.norm(second)
    return np.stack([first, second, np.cross(first, second)])


def _cone_votes(voters: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """How many unsigned unit normals lie within ``CONE_DEG`` of each unit direction.

    Why a k-d tree: a normal n is in the cone of d when n or -n lies within the cone's chord of d,
    so counting neighbours touches only the few (voter, direction) pairs that vote, not all of them.
    """
    chord = 2.0 * math.sin(math.radians(CONE_DEG) / 2.0)
    signed = np.concatenate([voters, -voters]).astype(np.float64)
    return cKDTree(signed).query_ball_point(directions, chord, return_length=True)


def _refined(normals: np.ndarray, direction: np.ndarray, rounds: int = 3) -> np.ndarray:
    """The principal direction of the normals in a cone around ``direction``, re-centred a few times."""
    cos_cone = math.cos(math.radians(CONE_DEG))
    for _ in range(rounds):
        near = normals[np.abs(normals @ direction) >= cos_cone]
        if len(near) < 3:
            break
        _, vectors = np.linalg.eigh(near.T @ near)
        direction = vectors[:, -1] * (1.0 if vectors[:, -1] @ direction >= 0 else -1.0)
    return direction / np.linalg.norm(direction)


def _hemisphere(count: int) -> np.ndarray:
    """``count`` near-uniform unit vectors with z >= 0 (a Fibonacci lattice)."""
    i = np.arange(count) + 0.5
    z = i / count
    r = np.sqrt(1 - z * z)
    phi = i * math.pi * (3 - math.sqrt(5))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _extent_and_skew(h: np.ndarray) -> tuple[float, float]:
    """Trimmed extent along one axis, and where the mass lies: the mean position (0..1) minus 1/2,
    of all points plus of the points between the two end planes."""
    lo, hi = np.percentile(h, [TRIM_PERCENT, 100 - TRIM_PERCENT])
    extent = float(hi - lo)
    if extent <= 0:
        return 0.0, 0.0
    inner = h[(h > lo + INNER_MARGIN_M) & (h < hi - INNER_MARGIN_M)]
    skew = float(np.mean((h - lo) / extent)) - 0.5
    if len(inner):
        skew += float(np.mean((inner - lo) / extent)) - 0.5
    return extent, skew


def furniture_skews(h: np.ndarray) -> np.ndarray:
    """The mass skew along each axis of the points inside all six end planes [N, 3] -> [3].

    Why: floor, ceiling and walls are what scan artifacts remove (an unscanned wall, a partial
    ceiling) and they skew the mass of all points sideways; what is left inside them is mostly
    furniture, and furniture stands on the floor. Zeros where too few points are left."""
    lo, hi = np.percentile(h, [TRIM_PERCENT, 100 - TRIM_PERCENT], axis=0)
    extent = hi - lo
    inside = ((h > lo + FURNITURE_MARGIN_M) & (h < hi - FURNITURE_MARGIN_M)).all(axis=1)
    if inside.sum() < MIN_FURNITURE_POINTS or (extent <= 2 * FURNITURE_MARGIN_M).any():
        return np.zeros(3)
    return ((h[inside] - lo) / extent).mean(axis=0) - 0.5


def _vertical_axis(axes: np.ndarray, extents: np.ndarray, skews: np.ndarray,
                   furniture: np.ndarray | None = None) -> int | None:
    """Which axis is vertical: the file's y (within ``MAX_TILT_DEG``) when the rules of the module
    docstring say so, else the file's z when it could be a storey's height, else None (undecided)."""
    file_z = int(np.argmax(np.abs(axes[:, 2])))
    near_y = math.cos(math.radians(MAX_TILT_DEG))
    candidates = [i for i in range(3) if i != file_z and abs(axes[i, 1]) >= near_y]
    file_y = candidates[0] if len(candidates) == 1 else None
    if extents[file_z] > KEEP_Z_MAX_M:
        return file_y if file_y is not None and extents[file_y] <= MAX_ROOM_HEIGHT_M else None
    if file_y is not None and _y_clearly_up(extents[file_y], abs(skews[file_y]), abs(skews[file_z])):
        return file_y
    if file_y is not None and furniture is not None and _furniture_says_y(extents, furniture, file_y, file_z):
        return file_y
    return file_z


def _furniture_says_y(extents: np.ndarray, furniture: np.ndarray, file_y: int, file_z: int) -> bool:
    """Both axes could be a room's height: y wins when its furniture lies clearly more at one end
    than z's does, each axis scored down by how far its extent is from a storey's height."""
    if not MIN_ROOM_HEIGHT_M <= extents[file_y] <= MAX_ROOM_HEIGHT_M:
        return False

    def score(i: int) -> float:
        low, high = STOREY_HEIGHT_M
        outside = max(0.0, extents[i] - high) + max(0.0, low - extents[i])
        return abs(float(furniture[i])) - HEIGHT_PENALTY * outside

    return score(file_y) > score(file_z) + FURNITURE_LEAD


def _y_clearly_up(y_extent: float, y_skew: float, z_skew: float) -> bool:
    """Both axes could be a room's height: y wins only with its mass at one end and z's even."""
    return (MIN_ROOM_HEIGHT_M <= y_extent <= MAX_ROOM_HEIGHT_M and y_skew >= Y_SKEW
            and z_skew <= Z_EVEN_SKEW and y_skew >= Z_EVEN_RATIO * z_skew)


def _mass_low_sign(axis: np.ndarray, skew: float) -> float:
    """+1 when ``axis`` points up: the mass lies at its low end; the camera-frame prior (y down)
    when the skew is too weak to say."""
    if abs(skew) < SIGN_SKEW:
        return 1.0 if axis[1] * Y_SIGN_PRIOR >= 0 else -1.0
    return -1.0 if skew > 0 else 1.0


def _sample(point_cloud: PointCloud | None, gaussians: GaussianSplat | None, seed: int) -> np.ndarray | None:
    """At most ``MAX_SAMPLE`` finite positions (float64): the point cloud's, else the opaque splats'."""
    if point_cloud is not None:
        xyz = np.asarray(point_cloud.xyz)
    elif gaussians is not None:
        xyz = np.asarray(gaussians.xyz)[np.asarray(gaussians.opacity) >= MIN_SPLAT_OPACITY]
    else:
        return None
    if len(xyz) > MAX_SAMPLE:
        xyz = xyz[np.sort(np.random.default_rng(seed).choice(len(xyz), MAX_SAMPLE, replace=False))]
    xyz = xyz.astype(np.float64)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    return xyz if len(xyz) else None
