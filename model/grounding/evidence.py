"""How much of the scan supports one decoded box: samples inside, observed surface, occupied interior.

Why: a language model writes what is likely, not only what is there (boxes in empty space, walls
that do not exist). The scan can say so. Every measure is taken on the occupied cells of the
scan (the voxel grid the writer already built, so it costs one sort per scene and a slice per
box), in the box's own frame:

* the *support band*: for a box taller than SUPPORT_MIN_HEIGHT, the cells in its lowest
  SUPPORT_BAND are left out of every measure. They are the floor or the shelf the object stands
  on, which a box anywhere on that surface would touch, so they say nothing about the object
  (and an object's underside is never scanned anyway);
* ``points``: scan samples (points and splats) inside the box grown by one cell;
* ``surface``: the share of the box's surface that is observed. Each face is cut into patches
  of about PATCH_SIZE (at most MAX_PATCHES a side); a patch is observed when an occupied cell
  lies in the face's shell (the outer SHELL_SHARE of the box along the face's normal, at least
  two cells, grown by one cell outwards). The surface share is the mean over the faces of the
  best-observed half of the box (three of its faces; the underside of a box taller than
  SUPPORT_MIN_HEIGHT does not count): a scan sees an object from one side, so its back or the
  face against a wall are missing on real objects too;
* ``height``: the share of the box's height (in slices of about PATCH_SIZE, at most MAX_PATCHES)
  that holds occupied cells: real furniture shows legs, seat and back, a box invented over
  uneven ground or a low clutter pile only its lowest slices;
* ``interior``: the share of the inside samples that lie in the box's core (inside every
  shell). High for a box cut through by a wall or a floor slab it should not contain; also
  high for furniture with inner surfaces (a seat, shelves), so it is reported but weighs little.

``evidence = (1 - exp(-points / POINTS_SCALE)) * (surface * height) ** SURFACE_POWER * (1 - INTERIOR_WEIGHT * interior)``:
no samples give 0, a box whose visible faces are all observed gives close to 1, and a box in
empty space or off the scanned surfaces falls towards 0. The constants were chosen on the
generated test rooms (see ``docs/grounding.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from graphwrit3r.model.geometry.box import Box

PATCH_SIZE = 0.1
MAX_PATCHES = 8
SHELL_SHARE = 0.2
POINTS_SCALE = 8.0
SURFACE_POWER = 0.5
INTERIOR_WEIGHT = 0.25
OBSERVED_FACES = 3
SUPPORT_BAND = 0.05
SUPPORT_MIN_HEIGHT = 0.2


@dataclass(frozen=True)
class ObjectEvidence:
    """The measures of one box and the score made of them."""

    points: int
    surface: float
    height: float
    interior: float
    evidence: float

    def detail(self) -> dict[str, float]:
        return {"points": float(self.points), "surface": round(self.surface, 4), "height": round(self.height, 4),
                "interior": round(self.interior, 4)}


class ScanCells:
    """Occupied cells of a scan (centres in metres, samples per cell), sorted by x for slicing."""

    def __init__(self, centers: np.ndarray, counts: np.ndarray, cell_size: float) -> None:
        centers = np.asarray(centers, np.float64).reshape(-1, 3)
        order = np.argsort(centers[:, 0], kind="stable")
        self.centers = centers[order]
        self.counts = np.asarray(counts, np.int64).reshape(-1)[order]
        self.cell_size = float(cell_size)
        # contiguous columns: every box's slice is tested along y and z, a strided column costs twice as much
        self._x, self._y, self._z = (np.ascontiguousarray(self.centers[:, k]) for k in range(3))

    def __len__(self) -> int:
        return int(self.centers.shape[0])

    def near(self, box: Box, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """Cells within the box's axis-aligned bounds grown by ``margin``: (centres, counts)."""
        corners = box.corners_xy()
        lo = np.r_[corners.min(axis=0) - margin, box.bottom - margin]
        hi = np.r_[corners.max(axis=0) + margin, box.top + margin]
        start, stop = np.searchsorted(self._x, [lo[0], hi[0]], side="left")
        y, z = self._y[start:stop], self._z[start:stop]
        keep = (y >= lo[1]) & (y <= hi[1]) & (z >= lo[2]) & (z <= hi[2])
        return self.centers[start:stop][keep], self.counts[start:stop][keep]


def object_evidence(box: Box, cells: ScanCells) -> ObjectEvidence:
    """The measures and evidence score of ``box`` against the scan's occupied cells."""
    margin = cells.cell_size
    xyz, counts = cells.near(box, margin)
    half = np.asarray(box.size, np.float64) / 2
    if len(xyz) == 0:
        return ObjectEvidence(0, 0.0, 0.0, 0.0, 0.0)
    local = np.c_[box.to_local_xy(xyz[:, :2]), xyz[:, 2] - box.center[2]]
    inside = np.all(np.abs(local) <= half + margin, axis=1)
    if box.size[2] > SUPPORT_MIN_HEIGHT:
        inside &= local[:, 2] > SUPPORT_BAND - half[2]
    local, counts = local[inside], counts[inside]
    points = int(counts.sum())
    if points == 0:
        return ObjectEvidence(0, 0.0, 0.0, 0.0, 0.0)
    shell = np.minimum(np.maximum(SHELL_SHARE * 2 * half, 2 * cells.cell_size), half)
    depth = half - np.abs(local)  # distance inside from the nearer face, per axis
    in_core = np.all(depth > shell, axis=1)
    tall = box.size[2] > SUPPORT_MIN_HEIGHT
    # patches along each axis: a face's patches are those of its two other axes, and the height's
    # slices are the patches along z, so one index per axis serves every face and the height
    patches = [int(min(max(round(2 * half[k] / PATCH_SIZE), 1), MAX_PATCHES)) for k in range(3)]
    patch = [
        np.clip(((local[:, k] + half[k]) / (2 * half[k]) * m).astype(np.int64), 0, m - 1)
        for k, m in enumerate(patches)
    ]
    on_shell = depth <= shell
    positive_side = local >= 0
    shares = []
    for axis in range(3):
        first, second = (k for k in range(3) if k != axis)
        face_patches = patch[first] * patches[second] + patch[second]
        for positive in (True, False):
            if axis == 2 and tall and not positive:
                continue  # the underside: only the support band, left out above
            on_face = on_shell[:, axis] & (positive_side[:, axis] == positive)
            observed = np.count_nonzero(np.bincount(face_patches[on_face], minlength=1))
            shares.append(observed / (patches[first] * patches[second]))
    surface = float(np.mean(sorted(shares, reverse=True)[:OBSERVED_FACES]))
    slices = patches[2]
    bottom_slice = int(np.clip((SUPPORT_BAND / (2 * half[2]) * slices), 0, slices - 1)) if tall else 0
    height = np.count_nonzero(np.bincount(patch[2])) / (slices - bottom_slice)
    interior = float(counts[in_core].sum() / points)
    return ObjectEvidence(points, surface, min(height, 1.0), interior, evidence_score(points, surface, min(height, 1.0), interior))


def evidence_score(points: float, surface: float, height: float, interior: float) -> float:
    """The module's formula, from the raw measures (also what ``evidence_detail`` holds)."""
    observed = (surface * height) ** SURFACE_POWER
    score = (1.0 - math.exp(-points / POINTS_SCALE)) * observed * (1.0 - INTERIOR_WEIGHT * interior)
    return float(min(max(score, 0.0), 1.0))
