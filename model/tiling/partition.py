"""Room partition of a large scan: a floor-level occupancy map cut at doors and narrow passages.

Why: the writer decodes a bounded window (the bundled model caps its input voxels), so a scan of
a whole floor would be downsampled into one coarse "room". Here the floor plan is split into
room-sized regions that are each decoded as a room (``model/tiling/merge.py`` joins the graphs).

The map (``cell_m`` cells, gravity-aligned scan, z up):

* *wall* cells hold samples both in a low band (``low_band`` above the floor: above the floor
  itself, below the tops of tables and beds) and in a high band (``high_band``: above furniture,
  below door lintels): walls, and tall furniture that stands against them. A door opening has
  samples only above the lintel, so it is not a wall;
* *inside* cells hold floor samples or anything low (furniture hides the floor beneath it),
  closed over small scan holes, less the wall cells;
* the distance transform of *inside* to the nearest wall or unobserved cell is small in door
  openings and narrow passages: cells farther than ``door_radius_m`` form the room *cores*, whose
  connected parts seed the rooms; the seeds then grow back over the inside cells (geodesically,
  so never through a wall), and regions smaller than ``min_room_m2`` join their largest neighbour.

When the map shows no structure (few wall cells, one region on a floor wider than a room), the
scan is covered by overlapping fixed tiles instead; a region wider than ``max_region_m`` or
larger than ``max_region_m2`` is tiled the same way. Every region keeps its cell mask, so the partition is explainable: its
outline polygon is returned in the graph's ``rooms`` layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from graphwrit3r.model.preprocess.framing import floor_height

MAX_GRID_CELLS = 1 << 24  # a floor plan larger than this uses coarser cells
MAX_OUTLINE_VERTICES = 128  # well within schemas.graph.ROOM_MAX_VERTICES


@dataclass(frozen=True)
class PartitionConfig:
    """Knobs of the partition (metres, m^2, counts)."""

    cell_m: float = 0.1
    door_radius_m: float = 0.5  # half the widest opening that still separates two rooms
    low_band: tuple[float, float] = (0.25, 1.0)  # above the floor
    high_band: tuple[float, float] = (1.4, 2.0)  # above the floor; door lintels start above 2.0 m
    floor_band_m: float = 0.12
    min_band_samples: int = 2  # per cell and band, for a wall
    close_holes_m: float = 0.3  # scan holes in the floor up to this size are closed
    min_room_m2: float = 2.0
    min_seed_m2: float = 0.3
    crop_margin_m: float = 0.35  # a region's crop reaches this far past its footprint (its walls)
    max_region_m: float = 20.0  # a region wider than this on either side is tiled (the model's bins span 32 m)
    max_region_m2: float = 100.0  # so is a region larger than this (an open-plan floor)
    tile_m: float = 8.0
    tile_overlap_m: float = 1.0
    min_wall_share: float = 0.02  # fewer wall cells than this share of the inside: no structure
    min_tile_samples: int = 200


@dataclass
class Region:
    """One region: its cell mask on the partition grid and its outline."""

    id: int
    label: str  # "room" (cut from the plan) or "tile" (fixed tiles)
    mask: np.ndarray  # [X, Y] bool on the partition grid
    polygon: np.ndarray  # [V, 2] counter-clockwise outline in the scan's frame
    area_m2: float


@dataclass
class Partition:
    """Regions of one scan on one grid (``origin`` is the grid's lower corner in the scan frame)."""

    origin: np.ndarray  # [2]
    cell_m: float
    shape: tuple[int, int]
    floor_z: float
    method: str  # "rooms", "tiles" or "single"
    regions: list[Region] = field(default_factory=list)
    labels: np.ndarray | None = None  # [X, Y] int, region index per cell, -1 outside every region

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Grid cells of ``xy`` and whether each lies on the grid."""
        ij = np.floor((np.asarray(xy, np.float64) - self.origin) / self.cell_m).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 1] >= 0) & (ij[:, 0] < self.shape[0]) & (ij[:, 1] < self.shape[1])
        return np.clip(ij[:, 0], 0, self.shape[0] - 1), np.clip(ij[:, 1], 0, self.shape[1] - 1), ok

    def region_of(self, xy: np.ndarray) -> np.ndarray:
        """Region index of each xy (its footprint, no margin), -1 where none."""
        i, j, ok = self.cells(xy)
        labels = self.labels if self.labels is not None else np.full(self.shape, -1)
        return np.where(ok, labels[i, j], -1)

    def crop_masks(self, xyz: np.ndarray, margin_m: float) -> list[np.ndarray]:
        """Per region, which samples its crop holds: its footprint grown by ``margin_m`` (walls included)."""
        i, j, ok = self.cells(xyz[:, :2])
        steps = max(int(math.ceil(margin_m / self.cell_m)), 0)
        masks = []
        for region in self.regions:
            grown = ndimage.binary_dilation(region.mask, iterations=steps) if steps else region.mask
            masks.append(ok & grown[i, j])
        return masks


def partition_floor(xyz: np.ndarray, config: PartitionConfig | None = None) -> Partition:
    """Regions of a gravity-aligned scan (``xyz`` [N, 3], z up)."""
    cfg = config or PartitionConfig()
    xyz = np.asarray(xyz)
    if len(xyz) == 0:
        raise ValueError("partition_floor needs samples")
    z = xyz[:, 2]
    floor = floor_height(z[:: max(len(z) // 2_000_000, 1)])
    floor_z = float(floor) if floor is not None else float(np.quantile(z, 0.01))
    lo = xyz[:, :2].min(axis=0).astype(np.float64) - cfg.cell_m
    span = xyz[:, :2].max(axis=0).astype(np.float64) - lo + cfg.cell_m
    cell = cfg.cell_m
    while np.prod(np.ceil(span / cell)) > MAX_GRID_CELLS:
        cell *= 2
    shape = tuple(int(v) for v in np.ceil(span / cell) + 1)
    part = Partition(lo, cell, shape, floor_z, "single")
    i, j, _ = part.cells(xyz[:, :2])
    flat = i * shape[1] + j
    height = z - floor_z

    def count(sel: np.ndarray) -> np.ndarray:
        return np.bincount(flat[sel], minlength=shape[0] * shape[1]).reshape(shape)

    low = count((height >= cfg.low_band[0]) & (height < cfg.low_band[1]))
    high = count((height >= cfg.high_band[0]) & (height < cfg.high_band[1]))
    floor_cells = count(np.abs(height) <= cfg.floor_band_m) > 0
    wall = (low >= cfg.min_band_samples) & (high >= cfg.min_band_samples)
    steps = max(int(round(cfg.close_holes_m / cell / 2)), 1)
    inside = ndimage.binary_closing(floor_cells | (low > 0), iterations=steps, border_value=0) & ~wall
    inside = ndimage.binary_opening(inside, iterations=1)  # drop one-cell slivers along walls
    if not inside.any():
        inside = floor_cells | (low > 0)
    labels = _rooms(inside, wall, cell, cfg)
    structured = wall.sum() >= cfg.min_wall_share * max(inside.sum(), 1)
    found = int(labels.max()) + 1
    too_big = _width(inside) * cell > cfg.max_region_m or inside.sum() * cell * cell > cfg.max_region_m2
    if not structured or (found <= 1 and too_big):
        part.method = "tiles"
        masks = [(m, "tile") for m in _tiles(inside, np.ones(shape, bool), cell, cfg)]
    else:
        part.method = "rooms" if found > 1 else "single"
        masks = []
        for k in range(found):
            mask = labels == k
            if _width(mask) * cell > cfg.max_region_m or mask.sum() * cell * cell > cfg.max_region_m2:
                masks += [(m, "tile") for m in _tiles(mask, mask, cell, cfg)]
            else:
                masks.append((mask, "room"))
    if len(masks) > 1:
        masks = [(m, label) for m, label in masks if m.sum() * cell * cell >= cfg.min_room_m2]
    part.labels = np.full(shape, -1, np.int64)
    for k, (mask, label) in enumerate(masks):
        part.labels[mask & (part.labels < 0)] = k
        part.regions.append(Region(k, label, mask, _outline(mask, part), float(mask.sum() * cell * cell)))
    return part


def _width(mask: np.ndarray) -> int:
    idx = np.array(mask.nonzero())
    return int(np.ptp(idx, axis=1).max()) + 1 if idx.size else 0


def _rooms(inside: np.ndarray, wall: np.ndarray, cell: float, cfg: PartitionConfig) -> np.ndarray:
    """Region index per cell (-1 outside): cores cut at passages, grown back, small ones merged."""
    dist = ndimage.distance_transform_edt(inside) * cell
    core = dist > cfg.door_radius_m
    seeds, n = ndimage.label(core)
    if n == 0:
        comp, n = ndimage.label(inside)
        return comp - 1
    sizes = np.bincount(seeds.ravel(), minlength=n + 1) * cell * cell
    keep = np.nonzero(sizes >= cfg.min_seed_m2)[0]
    keep = keep[keep > 0]
    if keep.size == 0:
        keep = np.array([int(np.argmax(sizes[1:])) + 1])
    remap = np.zeros(n + 1, np.int64)
    remap[keep] = np.arange(1, keep.size + 1)
    labels = remap[seeds]
    labels = _grow(labels, inside)
    labels = _merge_small(labels, inside, cell, cfg.min_room_m2)
    return labels - 1


def _grow(labels: np.ndarray, inside: np.ndarray, max_steps: int = 10_000) -> np.ndarray:
    """Grow the labels over the unlabelled inside cells, one cell ring per step (never through a wall)."""
    labels = labels.copy()
    for _ in range(max_steps):
        todo = inside & (labels == 0)
        if not todo.any():
            break
        grown = ndimage.grey_dilation(labels, size=(3, 3))
        take = todo & (grown > 0)
        if not take.any():
            break
        labels[take] = grown[take]
    return labels


def _merge_small(labels: np.ndarray, inside: np.ndarray, cell: float, min_m2: float) -> np.ndarray:
    """Regions below ``min_m2`` join the neighbour they share the most border with (or are left out)."""
    while True:
        n = int(labels.max())
        if n <= 1:
            break
        sizes = np.bincount(labels.ravel(), minlength=n + 1) * cell * cell
        sizes[0] = np.inf
        small = int(np.argmin(sizes))
        if sizes[small] >= min_m2:
            break
        ring = ndimage.binary_dilation(labels == small, iterations=2) & (labels > 0) & (labels != small)
        neighbours = np.bincount(labels[ring], minlength=n + 1)
        target = int(np.argmax(neighbours)) if neighbours.any() else 0
        labels[labels == small] = target
        labels = _relabel(labels)
    # inside cells no seed reached (cut off by walls) stay outside every region
    return labels


def _relabel(labels: np.ndarray) -> np.ndarray:
    used = np.unique(labels[labels > 0])
    remap = np.zeros(int(labels.max()) + 1, np.int64)
    remap[used] = np.arange(1, used.size + 1)
    return remap[labels]


def _tiles(occupied: np.ndarray, within: np.ndarray, cell: float, cfg: PartitionConfig) -> list[np.ndarray]:
    """Overlapping square tiles over ``occupied``'s bounds, each clipped to ``within``; empty ones left out."""
    idx = np.array(occupied.nonzero())
    if idx.size == 0:
        return [occupied]
    lo, hi = idx.min(axis=1), idx.max(axis=1) + 1
    size = max(int(round(cfg.tile_m / cell)), 1)
    stride = max(int(round((cfg.tile_m - cfg.tile_overlap_m) / cell)), 1)
    masks = []
    for x0 in _starts(lo[0], hi[0], size, stride):
        for y0 in _starts(lo[1], hi[1], size, stride):
            mask = np.zeros(occupied.shape, bool)
            mask[x0:x0 + size, y0:y0 + size] = True
            mask &= within & occupied
            if mask.sum() * cell * cell >= cfg.min_room_m2:
                masks.append(mask)
    return masks or [occupied]


def _starts(lo: int, hi: int, size: int, stride: int) -> list[int]:
    if hi - lo <= size:
        return [lo]
    count = int(math.ceil((hi - lo - size) / stride)) + 1
    return [int(round(lo + k * (hi - lo - size) / (count - 1))) for k in range(count)]


def _outline(mask: np.ndarray, part: Partition) -> np.ndarray:
    """Counter-clockwise convex outline of the mask's cells, in metres (scan frame)."""
    idx = np.argwhere(mask)
    corners = np.concatenate([idx + off for off in ((0, 0), (1, 0), (0, 1), (1, 1))]) * part.cell_m + part.origin
    try:
        hull = ConvexHull(corners)
    except (QhullError, ValueError):
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    outline = corners[hull.vertices]  # ConvexHull lists 2-D vertices counter-clockwise
    if len(outline) > MAX_OUTLINE_VERTICES:  # the schema's bound; every k-th vertex keeps the order
        outline = outline[np.linspace(0, len(outline), MAX_OUTLINE_VERTICES, endpoint=False).astype(int)]
    return outline


__all__ = ["Partition", "PartitionConfig", "Region", "partition_floor"]
