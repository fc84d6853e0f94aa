import math

from graphwrit3r.model.language.codec import (
    OBJECT_PATTERN,
    binned_object_to_scene,
    binned_to_text,
    graph_to_binned,
    parse_object,
)
from graphwrit3r.schemas import BinRanges, Relationship, SceneGraph, SceneObject


def _graph():
    return SceneGraph(
        objects=[
            SceneObject(id=7, label='shelf "tall"', center=(1.0, 2.0, 0.9), size=(1.0, 0.4, 1.8), yaw=2.0),
            SceneObject(id=3, label="book", center=(1.1, 2.0, 1.0), size=(0.2, 0.15, 0.03), yaw=-0.5),
        ],
        relationships=[Relationship(subject=3, predicate="lying on", object=7)],
    )


def test_binned_text_is_compact_and_renumbered():
    binned = graph_to_binned(_graph(), origin=(0.5, 1.0, 0.0), ranges=BinRanges())
    text = binned_to_text(binned)
    assert ": " not in text and ", " not in text
    assert text.startswith('{"objects":[{"id":0,"label":"shelf \\"tall\\"","center":[20,40,36]')
    assert text.endswith('"relationships":[{"subject":1,"predicate":"lying on","object":0}]}')


def test_round_trip_within_one_bin_and_yaw_modulo_half_turn():
    ranges = BinRanges()
    origin = (0.5, 1.0, 0.0)
    binned = graph_to_binned(_graph(), origin, ranges)
    text = binned_to_text(binned)
    for original, match in zip(_graph().objects, OBJECT_PATTERN.finditer(text), strict=True):
        back = binned_object_to_scene(parse_object(match), origin, ranges, None)
        assert back.label == original.label
        for a, b in zip(back.center, original.center, strict=True):
            assert abs(a - b) <= 0.025 / 2 + 1e-9
        for a, b in zip(back.size, original.size, strict=True):
            assert abs(a - b) <= 20 / 1280 / 2 + 1e-9
        diff = (back.yaw - original.yaw) % math.pi
        assert min(diff, math.pi - diff) <= 4 * math.pi / 1280 / 2 + 1e-9
