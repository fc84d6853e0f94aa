"""The writer's path for scans larger than one room: partition -> decode regions together -> merge.

Why here and not in ``graph_writer.py``: the one-room path stays as it was; the writer hands a
request to :func:`stream_partitioned` when :func:`wants_partition` says so, and this module calls
the writer back with one room-sized request per region (``partition`` off), so every region gets
the usual framing, voxel cap, grounding and duplicate merging. Memory stays bounded: a region's
crop is at most its share of the scan plus its walls, and regions are decoded ``batch_regions``
at a time.

The scan is first turned like any other (gravity along -z, walls along x and y) so the floor plan
is axis-aligned; each region's graph comes back in that turned frame, is merged there
(``merge.py``), and the merged objects and room outlines are turned back into the input frame.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from graphwrit3r.model.generation.decoding import DecodeEvent
from graphwrit3r.model.generation.scene_run import SceneRequest
from graphwrit3r.model.io.clean import take_rows
from graphwrit3r.model.io.types import GaussianSplat, PointCloud, ScanFormatError
from graphwrit3r.model.preprocess.upright import upright_scans
from graphwrit3r.model.preprocess.wall_alignment import WallAlignment
from graphwrit3r.schemas.graph import Frame, GraphWarning, SceneGraph
from graphwrit3r.schemas.options import GenerateOptions, Partition, UpAxis

from .merge import merge_regions
from .partition import PartitionConfig, partition_floor


class TilingError(ScanFormatError):
    """A scan beyond the partition's limits (``floor_too_large``, ``too_many_regions``): a 422, not a crash."""


@dataclass(frozen=True)
class TilingLimits:
    """Explicit bounds of the partitioned path (server settings set them)."""

    room_window_m: float = 14.0  # partition=auto splits scans wider than this in plan (the v3 rooms fit 12 m)
    max_area_m2: float = 2500.0  # plan bounding-box area beyond which a scan is refused
    max_regions: int = 32  # regions beyond which a scan is refused
    batch_regions: int = 4  # regions decoded together (memory grows with this, not with the floor)
    partition: PartitionConfig = PartitionConfig()


def plan_extent(point_cloud: PointCloud | None, gaussians: GaussianSplat | None, up_axis: UpAxis) -> tuple[float, float]:
    """The scan's two horizontal extents (metres) as uploaded; cheap (no gravity estimate)."""
    lo, hi = [], []
    for scan in (point_cloud, gaussians):
        if scan is not None and len(scan):
            lo.append(scan.xyz.min(axis=0))
            hi.append(scan.xyz.max(axis=0))
    if not lo:
        return 0.0, 0.0
    ext = np.max(hi, axis=0) - np.min(lo, axis=0)
    if up_axis is UpAxis.Z:
        horizontal = ext[[0, 1]]
    elif up_axis in (UpAxis.Y, UpAxis.NEG_Y):
        horizontal = ext[[0, 2]]
    else:
        horizontal = np.sort(ext)[1:]
    return float(horizontal[0]), float(horizontal[1])


def check_floor_area(point_cloud: PointCloud | None, gaussians: GaussianSplat | None, options: GenerateOptions,
                     limits: TilingLimits) -> None:
    """Raise ``floor_too_large`` when a scan that would be partitioned exceeds ``max_area_m2`` in plan."""
    if options.partition is Partition.OFF or options.objects is not None:
        return
    a, b = plan_extent(point_cloud, gaussians, options.up_axis)
    if a * b > limits.max_area_m2:
        raise TilingError(
            "floor_too_large",
            f"the scan covers {a:.1f} m x {b:.1f} m = {a * b:.0f} m2 in plan; at most {limits.max_area_m2:g} m2 is decoded",
            {"area_m2": round(a * b, 1), "max_area_m2": limits.max_area_m2},
        )


def wants_partition(request: SceneRequest | Mapping, options: GenerateOptions, limits: TilingLimits) -> bool:
    """Whether this request takes the partitioned path."""
    if options.objects is not None or options.partition is Partition.OFF:
        return False
    if options.partition in (Partition.ROOMS, Partition.TILES):
        return True
    if isinstance(request, SceneRequest):
        scans = request.point_cloud, request.gaussians
    else:
        scans = request.get("point_cloud"), request.get("gaussians")
    return max(plan_extent(*scans, options.up_axis)) > limits.room_window_m


def stream_partitioned(
    writer, request: SceneRequest, limits: TilingLimits, should_stop: Callable[[], bool] | None, scene: int = 0,
) -> Iterator[DecodeEvent]:
    """Events of one partitioned scan, tagged ``scene``: stages with per-room progress, the merged
    objects and relationships, then the graph."""
    started = time.perf_counter()
    options = request.options
    yield DecodeEvent("stage", {"stage": "partition"}, scene)
    check_floor_area(request.point_cloud, request.gaussians, options, limits)
    upright = upright_scans(request.point_cloud, request.gaussians, options.up_axis, options.align_walls,
                            seed=options.seed or 0)
    gravity, alignment = upright.gravity, upright.wall_alignment
    scans = [upright.point_cloud, upright.gaussians]
    present = [s.xyz for s in scans if s is not None and len(s)]
    if not present:
        raise TilingError("empty_scan", "the scan holds no samples to partition")
    config = limits.partition
    if options.partition is Partition.TILES:
        config = replace(config, min_wall_share=float("inf"))  # no structure counts: fixed tiles
    partition = partition_floor(np.concatenate(present), config)
    if len(partition.regions) > limits.max_regions:
        raise TilingError(
            "too_many_regions",
            f"the scan splits into {len(partition.regions)} regions; at most {limits.max_regions} are decoded",
            {"regions": len(partition.regions), "max_regions": limits.max_regions},
        )
    crops = [_crops(s, partition, config.crop_margin_m) for s in scans]
    region_options = options.model_copy(update={"partition": Partition.OFF, "align_walls": False, "up_axis": UpAxis.Z})
    requests = [SceneRequest(crops[0][k], crops[1][k], region_options) for k in range(len(partition.regions))]
    t_part = time.perf_counter()
    graphs: list[SceneGraph | None] = [None] * len(requests)
    tokens = 0
    total = len(requests)
    for first in range(0, total, max(limits.batch_regions, 1)):
        chunk = list(range(first, min(first + limits.batch_regions, total)))
        yield DecodeEvent("stage", {"stage": "decode", "rooms_done": first, "rooms": total}, scene)
        chunk_tokens = {}
        for event in writer.stream_batch([requests[k] for k in chunk], should_stop=should_stop):
            if event.type == "progress":
                chunk_tokens[event.scene] = int(event.data.get("tokens", 0))
                yield DecodeEvent("progress", {"tokens": tokens + sum(chunk_tokens.values())}, scene)
            elif event.type == "graph":
                graphs[chunk[event.scene]] = event.data["graph"]
                chunk_tokens[event.scene] = int(event.data.get("tokens", chunk_tokens.get(event.scene, 0)))
        tokens += sum(chunk_tokens.values())
        if should_stop is not None and should_stop():
            return
    t_dec = time.perf_counter()
    yield DecodeEvent("stage", {"stage": "merge", "rooms_done": total, "rooms": total}, scene)
    merged = merge_regions(partition, [g or SceneGraph() for g in graphs], options.merge_iou, options.predicates)
    objects = [alignment.object_to_input(o) for o in merged.objects]
    rooms = [r.model_copy(update={"polygon": _turned(alignment, r.polygon)}) for r in merged.rooms]
    for obj in objects:
        yield DecodeEvent("object", {"object": obj.model_dump(mode="json")}, scene)
    for rel in merged.relationships:
        yield DecodeEvent("relationship", {"relationship": rel.model_dump(mode="json")}, scene)
    timings = {
        "partition": (t_part - started) * 1000,
        "regions": (t_dec - t_part) * 1000,  # voxelize, encode, decode and ground every region
        "merge": (time.perf_counter() - t_dec) * 1000,
    }
    graph = SceneGraph(
        model=writer.info,
        inputs=request.scan_inputs(),
        objects=objects,
        relationships=merged.relationships,
        rooms=rooms,
        timings_ms=timings,
        warnings=_warnings(graphs, partition.method),
    )
    if not gravity.is_identity:
        graph.frame = Frame(to_input=gravity.inverse().matrix())
    yield DecodeEvent("graph", {"graph": graph, "tokens": tokens, "text": ""}, scene)


def _crops(scan: PointCloud | GaussianSplat | None, partition, margin: float) -> list:
    if scan is None:
        return [None] * len(partition.regions)
    unreported = replace(scan, report=None)  # the upload's read report belongs to the whole scan
    return [take_rows(unreported, mask) if mask.any() else None for mask in partition.crop_masks(scan.xyz, margin)]


def _turned(alignment: WallAlignment, polygon: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    xy = np.asarray(polygon, np.float64)
    back = alignment.to_input(np.c_[xy, np.zeros(len(xy))])
    return [(round(float(x), 4), round(float(y), 4)) for x, y in back[:, :2]]


def _warnings(graphs: Sequence[SceneGraph | None], method: str) -> list[GraphWarning]:
    seen: dict[str, GraphWarning] = {}
    if method == "tiles":
        seen["partition_tiles"] = GraphWarning(
            code="partition_tiles", message="the scan showed no walls to split it at; it was decoded in overlapping fixed tiles"
        )
    for g in graphs:
        for w in g.warnings if g is not None else ():
            seen.setdefault(w.code, w)
    return list(seen.values())[:100]


__all__ = ["TilingError", "TilingLimits", "check_floor_area", "plan_extent", "stream_partitioned", "wants_partition"]
