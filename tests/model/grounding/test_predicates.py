"""The shared predicate rules: each rule on hand-made boxes, graded scores, and the split judged / not judged."""

import math

import pytest

from graphwrit3r.model.geometry.box import Box
from graphwrit3r.model.grounding.predicates import (
    HEIGHT_MIN,
    JUDGED,
    UNJUDGED,
    consistency,
    inside_share,
    is_hanging_in,
    is_higher,
    is_inside,
    is_lower,
    is_smaller,
    rest_score,
    side_of,
)
from graphwrit3r.schemas.vocab import predicates_3dssg

SOFA = Box((0.0, 0.0, 0.45), (2.0, 0.9, 0.9), 0.0)  # faces +y
TABLE = Box((0.0, 0.0, 0.375), (1.2, 0.8, 0.75), 0.0)


def test_every_3dssg_predicate_is_either_judged_or_not():
    vocab = set(predicates_3dssg())
    assert vocab == JUDGED | UNJUDGED
    assert not JUDGED & UNJUDGED


@pytest.mark.parametrize("predicate", sorted(UNJUDGED) + ["floating above", "is near"])
def test_unjudged_predicates_get_none(predicate):
    assert consistency(predicate, SOFA, TABLE) is None


@pytest.mark.parametrize(
    ("xy", "side"),
    [((0.0, 1.5), "front"), ((0.0, -1.5), "behind"), ((2.0, 0.0), "right"), ((-2.0, 0.0), "left"),
     ((2.0, 2.0), None), ((0.1, 0.1), None)],
)
def test_side_of_reads_the_reference_objects_own_frame(xy, side):
    other = Box((xy[0], xy[1], 0.4), (0.5, 0.5, 0.8), 0.0)
    assert side_of(other, SOFA) == side
    # the same layout turned a quarter turn: the answer follows the sofa, not the world axes
    turned_sofa = Box(SOFA.center, SOFA.size, math.pi / 2)
    turned_other = Box((-xy[1], xy[0], 0.4), (0.5, 0.5, 0.8), 0.3)
    assert side_of(turned_other, turned_sofa) == side
    if side is not None:
        assert consistency(side, other, SOFA) == 1.0
        wrong = {"front": "behind", "behind": "front", "left": "right", "right": "left"}[side]
        assert consistency(wrong, other, SOFA) < 0.01


def test_comparatives():
    shelf = Box((3.0, 0.0, 1.0), (0.8, 0.3, 2.0), 0.0)
    stool = Box((3.0, 1.0, 0.225), (0.4, 0.4, 0.45), 0.0)
    assert is_higher(shelf, stool) and is_lower(stool, shelf) and not is_higher(stool, shelf)
    almost_top = TABLE.top + HEIGHT_MIN - 0.01
    almost = Box((0.0, 0.0, almost_top / 2), (0.3, 0.3, almost_top), 0.0)
    assert not is_higher(almost, TABLE)
    assert is_higher(Box((0.0, 0.0, (almost_top + 0.02) / 2), (0.3, 0.3, almost_top + 0.02), 0.0), TABLE)
    assert is_smaller(stool, shelf) and not is_smaller(shelf, stool)
    assert consistency("higher than", shelf, stool) == 1.0
    assert consistency("lower than", shelf, stool) < 0.01
    assert consistency("bigger than", shelf, stool) == 1.0 and consistency("smaller than", shelf, stool) == 0.0
    assert consistency("smaller than", stool, shelf) == 1.0


def test_inside_and_hanging_in():
    wardrobe = Box((0.0, 0.0, 1.0), (1.2, 0.6, 2.0), 0.0)
    shirt = Box((0.0, 0.0, 1.3), (0.5, 0.3, 0.8), 0.0)
    shoes = Box((0.0, 0.0, 0.05 + 0.001), (0.3, 0.3, 0.1), 0.0)
    half_out = Box((0.6, 0.0, 1.3), (0.5, 0.3, 0.8), 0.0)
    assert inside_share(shirt, wardrobe) == pytest.approx(1.0)
    assert inside_share(half_out, wardrobe) == pytest.approx(0.5)
    assert is_inside(shirt, wardrobe) and not is_inside(half_out, wardrobe)
    assert is_hanging_in(shirt, wardrobe) and not is_hanging_in(Box((0, 0, 0.05), (0.3, 0.3, 0.1), 0.0), wardrobe)
    assert is_inside(shoes, wardrobe)
    assert consistency("inside", half_out, wardrobe) == pytest.approx(0.5)
    assert consistency("inside", Box((1.5, 0.0, 0.375), (1.2, 0.8, 0.75), 0.0), wardrobe) < 0.1


def test_support_scores():
    cup = Box((0.1, 0.1, TABLE.top + 0.05), (0.08, 0.08, 0.1), 0.0)
    book = Box((-0.2, 0.0, TABLE.top + 0.02), (0.25, 0.2, 0.04), 0.0)
    assert consistency("standing on", cup, TABLE) == 1.0
    assert consistency("lying on", book, TABLE) == 1.0
    assert consistency("supported by", cup, TABLE) == 1.0
    assert consistency("lying on", cup, TABLE) < 0.5  # right support, wrong pose
    floating = Box((0.1, 0.1, TABLE.top + 0.5), (0.08, 0.08, 0.1), 0.0)
    assert consistency("standing on", floating, TABLE) < 0.05
    beside = Box((2.0, 0.0, TABLE.top + 0.05), (0.08, 0.08, 0.1), 0.0)
    assert consistency("standing on", beside, TABLE) < 0.05
    # reversed: the table does not stand on the cup
    assert consistency("standing on", TABLE, cup) < 0.05
    # a pillow on a bed's mattress, below the headboard's top: a lower surface of the bed
    bed = Box((0.0, 0.0, 0.6), (1.6, 2.1, 1.2), 0.0)
    pillow = Box((0.0, 0.8, 0.6), (0.6, 0.4, 0.15), 0.0)
    assert 0.5 < rest_score(pillow, bed) < 1.0


def test_wall_scores():
    wall = Box((0, -0.05, 1.5), (5, 0.1, 3), 0.0)
    door = Box((1, 0.0, 1.05), (1.0, 0.06, 2.1), 0.0)
    picture = Box((0, 0.015, 1.6), (0.5, 0.03, 0.4), 0.0)
    far = Box((0, 1.0, 1.6), (0.5, 0.03, 0.4), 0.0)
    chair = Box((0, 0.3, 0.45), (0.5, 0.5, 0.9), 0.0)
    assert consistency("attached to", door, wall) == 1.0
    assert consistency("hanging on", picture, wall, floor_top=0.0) == 1.0
    assert consistency("hanging on", far, wall, floor_top=0.0) < 0.01
    assert consistency("attached to", far, wall) < 0.01
    assert consistency("hanging on", chair, wall, floor_top=0.0) < 0.5  # on the floor, not hanging


def test_close_by_falls_off_with_the_gap():
    near = Box((0.0, 0.9, 0.4), (0.5, 0.5, 0.8), 0.0)
    far = Box((0.0, 3.0, 0.4), (0.5, 0.5, 0.8), 0.0)
    assert consistency("close by", near, SOFA) == 1.0
    assert consistency("close by", far, SOFA) < 0.01
    assert consistency("Close  By", near, SOFA) == 1.0  # case and spaces as the decoder may write them
