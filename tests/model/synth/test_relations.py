"""Each generated relationship is re-checked here with independent geometry (numpy on corners)."""

import math

import numpy as np
import pytest

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.synth.relations import (
    LYING_RATIO,
    REST_TOL,
    WALL_CONTACT,
    is_upright,
    support_predicate,
    wall_predicate,
)

from .conftest import LIGHT_CONFIG

SUPPORT = {"standing on", "lying on", "standing in", "lying in", "hanging on", "attached to"}
STRUCTURE = {"floor", "wall", "ceiling"}


def _local(xy, center, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(xy, float) - np.asarray(center[:2], float)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def _inside_footprint(xy, box: Box, tol=1e-6):
    loc = _local(xy, box.center, box.yaw)
    return abs(loc[0]) <= box.size[0] / 2 + tol and abs(loc[1]) <= box.size[1] / 2 + tol


def _corners(center, size, yaw):
    sx, sy = size[0] / 2, size[1] / 2
    local = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]])
    c, s = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center[:2])


def _boundary_samples(center, size, yaw, n=60):
    c = _corners(center, size, yaw)
    t = np.linspace(0, 1, n)[:, None]
    return np.concatenate([c[i] + t * (c[(i + 1) % 4] - c[i]) for i in range(4)])


def _footprint_distance(a, b):
    pa, pb = _boundary_samples(a.center, a.size, a.yaw), _boundary_samples(b.center, b.size, b.yaw)
    return np.linalg.norm(pa[:, None] - pb[None], axis=-1).min()


def _check_support(obj, parent_parts, predicate):
    b = obj
    rest = [p for p in parent_parts if abs((b.center[2] - b.size[2] / 2) - (p.center[2] + p.size[2] / 2)) <= REST_TOL + 1e-3
            and _inside_footprint(b.center[:2], p, 1e-3)]
    assert rest, f"{predicate}: bottom does not touch a supporting part"
    upright = b.size[2] >= LYING_RATIO * max(b.size[0], b.size[1]) - 1e-4
    assert predicate.split()[0] == ("standing" if upright else "lying")
    top = b.center[2] + b.size[2] / 2
    covered = any(p.center[2] - p.size[2] / 2 >= top - 0.006 and _inside_footprint(b.center[:2], p) for p in parent_parts)
    assert predicate.split()[1] == ("in" if covered else "on")


def _check_wall(obj, wall, floor_top, predicate):
    # depth of the subject's corners along the wall's inward normal, from the wall's inner face
    loc = _local(_corners(obj.center, obj.size, obj.yaw), wall.center, wall.yaw)
    behind = wall.size[1] / 2 - loc[:, 1].min()  # > 0: the subject reaches into the wall
    along = np.abs(loc[:, 0]).max()
    assert along <= wall.size[0] / 2 + 1e-3
    if predicate == "attached to":
        assert behind >= 0.004
    else:
        assert predicate == "hanging on"
        assert -WALL_CONTACT - 1e-3 <= behind < 0.006
        assert obj.center[2] - obj.size[2] / 2 > floor_top


def check_relationships(s) -> set[str]:
    """Assert every relationship of scene ``s`` against its rule; returns the predicates seen."""
    checked = set()
    graph_boxes = {o.id: Box(o.center, o.size, o.yaw) for o in s.graph.objects}
    labels = {o.id: o.label for o in s.graph.objects}
    floor_top = max(b.center[2] + b.size[2] / 2 for i, b in graph_boxes.items() if labels[i] == "floor")
    for r in s.graph.relationships:
        a, b = graph_boxes[r.subject], graph_boxes[r.object]
        if r.predicate in ("standing on", "lying on", "standing in", "lying in"):
            _check_support(a, s.objects[r.object].parts, r.predicate)
        elif r.predicate in ("hanging on", "attached to"):
            assert labels[r.object] == "wall"
            _check_wall(a, b, floor_top, r.predicate)
        elif r.predicate == "close by":
            assert r.subject < r.object
            assert _footprint_distance(a, b) <= LIGHT_CONFIG.close_by_distance + 0.01
        elif r.predicate == "bigger than":
            assert np.prod(a.size) >= LIGHT_CONFIG.bigger_ratio * np.prod(b.size) * 0.999
            assert any(q.predicate == "close by" and {q.subject, q.object} == {r.subject, r.object}
                       for q in s.graph.relationships)
        elif r.predicate == "front":
            assert s.objects[r.object].has_front
            loc = _local(np.asarray(a.center[:2]), b.center, b.yaw)
            assert loc[1] > b.size[1] / 2 - 1e-3 and abs(loc[0]) <= b.size[0] / 2 + 1e-3
            assert any(q.predicate == "close by" and {q.subject, q.object} == {r.subject, r.object}
                       for q in s.graph.relationships)
        else:
            pytest.fail(f"unexpected predicate {r.predicate}")
        checked.add(r.predicate)
    return checked


def test_every_relationship_satisfies_its_rule(scenes):
    checked = set().union(*(check_relationships(s) for s in scenes))
    assert {"standing on", "close by", "attached to", "hanging on", "front"} <= checked


def test_every_non_structural_object_has_one_support(scenes):
    for s in scenes:
        labels = {o.id: o.label for o in s.graph.objects}
        support = {}
        for r in s.graph.relationships:
            if r.predicate in SUPPORT:
                support.setdefault(r.subject, []).append(r.object)
        for o in s.graph.objects:
            if o.label in STRUCTURE:
                assert o.id not in support
            else:
                assert len(support.get(o.id, [])) == 1, (s.name, o.label)
                assert support[o.id][0] != o.id and labels[support[o.id][0]] != "ceiling"


def test_support_rule_on_hand_made_boxes():
    table_top = Box((0, 0, 0.74), (1.2, 0.8, 0.02), 0.3)
    cup = Box((0.1, 0.1, 0.80), (0.08, 0.08, 0.10), 0.3)
    book = Box((-0.2, 0.0, 0.77), (0.2, 0.25, 0.04), 0.3)
    assert support_predicate(cup, (table_top,)) == "standing on"
    assert support_predicate(book, (table_top,)) == "lying on"
    floating = Box((0.1, 0.1, 0.9), (0.08, 0.08, 0.1), 0.3)
    assert support_predicate(floating, (table_top,)) is None
    off_edge = Box((1.0, 0.0, 0.80), (0.08, 0.08, 0.10), 0.3)
    assert support_predicate(off_edge, (table_top,)) is None
    shelf_board = Box((0, 0, 1.0), (0.8, 0.3, 0.02), 0.0)
    book_in = Box((0, 0, 0.88), (0.03, 0.2, 0.2), 0.0)
    lower = Box((0, 0, 0.77), (0.8, 0.3, 0.02), 0.0)
    assert support_predicate(book_in, (lower, shelf_board)) == "standing in"
    assert is_upright(book_in) and not is_upright(book)


def test_wall_rule_on_hand_made_boxes():
    wall = Box((0, -0.05, 1.5), (5, 0.1, 3), 0.0)
    door = Box((1, 0.0, 1.05), (1.0, 0.06, 2.1), 0.0)
    picture = Box((0, 0.015, 1.6), (0.5, 0.03, 0.4), 0.0)
    far = Box((0, 0.5, 1.6), (0.5, 0.03, 0.4), 0.0)
    assert wall_predicate(door, wall, 0.0) == "attached to"
    assert wall_predicate(picture, wall, 0.0) == "hanging on"
    assert wall_predicate(far, wall, 0.0) is None
