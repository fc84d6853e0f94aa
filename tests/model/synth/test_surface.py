"""Scan realism contracts: nothing inside solids, boxes enclose their objects' samples, flat splats."""

import numpy as np

from graphwrit3r.model.geometry.box import Box

from .conftest import noiseless_scenes


def _inside(points, box: Box, shrink: float) -> np.ndarray:
    c, s = np.cos(box.yaw), np.sin(box.yaw)
    d = points - np.asarray(box.center)
    lx, ly = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    h = np.asarray(box.size) / 2 - shrink
    return (np.abs(lx) < h[0]) & (np.abs(ly) < h[1]) & (np.abs(d[:, 2]) < h[2])


def _all_parts(scene):
    return [p for o in scene.objects for p in o.parts]


def test_no_points_inside_solids_without_noise():
    for s in noiseless_scenes():
        xyz = s.point_cloud.xyz.astype(np.float64)
        for part in _all_parts(s):
            assert not _inside(xyz, part, 1e-3).any()


def test_no_points_deep_inside_solids_with_noise(scenes):
    for s in scenes[:4]:
        xyz = s.point_cloud.xyz.astype(np.float64)
        splats = s.gaussians.xyz[s.splat_object_ids >= 0].astype(np.float64)
        for part in _all_parts(s):
            assert not _inside(xyz, part, 0.03).any()
            assert _inside(splats, part, 0.05).sum() == 0


def test_boxes_enclose_their_objects_points(scenes):
    for s in scenes:
        xyz = s.point_cloud.xyz.astype(np.float64)
        splats = s.gaussians.xyz.astype(np.float64)
        for o in s.graph.objects:
            box = Box(o.center, o.size, o.yaw)
            mine = xyz[s.point_object_ids == o.id]
            if len(mine) >= 20:  # depth noise: 5 mm
                assert _inside(mine, box, -0.02).mean() > 0.98, (s.name, o.label)
            mine = splats[s.splat_object_ids == o.id]
            if len(mine) >= 20:  # blurred splats sit ~1 cm off their surface
                assert _inside(mine, box, -0.04).mean() > 0.98, (s.name, o.label)


def test_every_object_is_visible_in_both_modalities(scenes):
    """Objects with a fair surface area get samples in both scans (tiny ones may get none at low density)."""
    for s in scenes:
        n = len(s.graph.objects)
        seen_points = np.bincount(s.point_object_ids, minlength=n)
        seen_splats = np.bincount(s.splat_object_ids[s.splat_object_ids >= 0], minlength=n)
        for o in s.graph.objects:
            a, b, c = o.size
            if 2 * (a * b + b * c + c * a) >= 0.3:
                assert seen_points[o.id] > 0 and seen_splats[o.id] > 0, (s.name, o.label)


def _rotation(q):
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def test_splats_are_flat_along_the_surface():
    s = noiseless_scenes()[0]
    g = s.gaussians
    floor_id = next(o.id for o in s.graph.objects if o.label == "floor")
    floor_top = s.objects[floor_id].box.top
    on_floor = (s.splat_object_ids == floor_id) & (np.abs(g.xyz[:, 2] - floor_top) < 1e-4)
    assert on_floor.sum() > 100
    r = _rotation(g.quat[on_floor].astype(np.float64))
    thin_axis = r[:, :, 2]  # third column: the axis of scale[2]
    assert np.allclose(np.abs(thin_axis[:, 2]), 1.0, atol=1e-4)
    assert (g.scale[on_floor, 2] < g.scale[on_floor, :2].min(axis=1)).all()


def _boxes_overlap(a: Box, b: Box, shrink: float) -> bool:
    """Separating-axis test of two yaw-only boxes, each shrunk by ``shrink`` (touching is not overlap)."""
    if min(a.top, b.top) - max(a.bottom, b.bottom) <= 2 * shrink:
        return False
    polys = []
    for box in (a, b):
        c, s = np.cos(box.yaw), np.sin(box.yaw)
        hx, hy = box.size[0] / 2 - shrink, box.size[1] / 2 - shrink
        if hx <= 0 or hy <= 0:
            return False
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        polys.append(local @ np.array([[c, s], [-s, c]]) + np.asarray(box.center[:2]))
    for poly in polys:
        edges = np.roll(poly, -1, axis=0) - poly
        for n in np.stack([-edges[:, 1], edges[:, 0]], axis=1):
            pa, pb = polys[0] @ n, polys[1] @ n
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def test_objects_do_not_interpenetrate(scenes):
    """Parts of different objects may touch but not overlap; only wall items sit in their wall
    and walls overlap each other at the corners."""
    for s in scenes:
        objs = s.objects
        for i, a in enumerate(objs):
            for j in range(i + 1, len(objs)):
                b = objs[j]
                if a.label == b.label == "wall":
                    continue
                if (a.parent == j and a.label in WALL_ITEMS) or (b.parent == i and b.label in WALL_ITEMS):
                    continue
                if not _boxes_overlap(a.box, b.box, 0.005):
                    continue
                for pa in a.parts:
                    for pb in b.parts:
                        assert not _boxes_overlap(pa, pb, 0.005), (s.name, a.label, b.label)


WALL_ITEMS = {"door", "window", "curtain", "picture", "mirror", "clock"}
