"""The decoder grammars: exact counts, no self-loops, and every option limit at its maximum decodes."""

from __future__ import annotations

import re

import pytest
from pydantic import ValidationError

from graphwrit3r.model.language.grammar import BinVocabulary, objects_grammar, relationships_grammar
from graphwrit3r.schemas import GenerateOptions, GivenObject
from graphwrit3r.schemas.options import MAX_LABELS, MAX_OBJECTS, MAX_PREDICATES, MAX_RELATIONSHIPS

from ..conftest import random_room
from .conftest import accepts

REL = '{"subject":%d,"predicate":"near","object":%d}'
OBJ = '{"id":%d,"label":"chair","center":[1,2,3],"size":[4,5,6],"yaw":7}'


def _rule_depth(grammar: str) -> int:
    """Longest chain of rule references from ``start`` (the nesting llguidance recurses through)."""
    bodies = dict(line.split(": ", 1) for line in grammar.strip().splitlines())
    depth: dict[str, int] = {}

    def visit(name: str) -> int:
        if name not in depth:
            depth[name] = 0
            refs = {r for r in re.findall(r"\b[a-z]\w*\b", re.sub(r'"(?:[^"\\]|\\.)*"|/[^/]*/|<\[[^]]*\]>', "", bodies[name])) if r in bodies}
            depth[name] = 1 + max((visit(r) for r in refs), default=0)
        return depth[name]

    return visit("start")


@pytest.mark.parametrize("limit", [1, 2, 3, 5, 8, 13, 16])
def test_relationships_grammar_allows_exactly_up_to_the_limit(gtok, limit):
    grammar = relationships_grammar(gtok.bins, [0, 1, 2, 5], limit)
    for count in range(limit + 2):
        text = ",".join(REL % (i % 3, (i + 1) % 3) for i in range(count)) + "]}"
        assert accepts(gtok, grammar, text) == (count <= limit), count


@pytest.mark.parametrize("limit", [0, 1, 2, 3, 6, 11])
def test_objects_grammar_forces_ids_in_order_up_to_the_limit(gtok, limit):
    grammar = objects_grammar(gtok.bins, limit)
    for count in range(limit + 2):
        text = '{"objects":[' + ",".join(OBJ % i for i in range(count)) + '],"relationships":['
        assert accepts(gtok, grammar, text) == (count <= limit), count
    if limit >= 2:
        assert not accepts(gtok, grammar, '{"objects":[' + OBJ % 1 + '],"relationships":[')


@pytest.mark.parametrize("bins", ["tokens", "digits"])
def test_relationships_never_loop_and_name_only_known_ids(gtok, bins):
    vocabulary = gtok.bins if bins == "tokens" else BinVocabulary(num_bins=1280)
    ids = [0, 3, 4, 9, 12, 20, 21]
    grammar = relationships_grammar(vocabulary, ids, 4)
    for s in [*ids, 7]:
        for o in [*ids, 5]:
            assert accepts(gtok, grammar, REL % (s, o) + "]}") == (s != o and s in ids and o in ids), (s, o)


def test_grammar_depth_and_size_stay_small_at_the_limits(gtok):
    """Depth is logarithmic in every count; the relationship rules do not grow with max_relationships."""
    ids = list(range(MAX_OBJECTS))
    small, large = (relationships_grammar(gtok.bins, ids, n) for n in (10, MAX_RELATIONSHIPS))
    assert _rule_depth(large) <= 40
    assert len(large) < len(small) + 2000
    assert _rule_depth(objects_grammar(gtok.bins, MAX_OBJECTS)) <= 30
    digits = relationships_grammar(BinVocabulary(num_bins=1280), list(range(5000, 5000 + MAX_OBJECTS)), MAX_RELATIONSHIPS)
    assert len(digits) < 400 * MAX_OBJECTS  # O(n log n), not the n**2 of listing every other id per subject
    for grammar in (large, digits, objects_grammar(gtok.bins, MAX_OBJECTS)):
        gtok.matcher(grammar)


def test_long_relationship_lists_are_accepted_at_the_maximum(gtok):
    grammar = relationships_grammar(gtok.bins, list(range(MAX_OBJECTS)), MAX_RELATIONSHIPS)
    text = ",".join(REL % (i % MAX_OBJECTS, (i + 7) % MAX_OBJECTS) for i in range(600)) + "]}"
    assert accepts(gtok, grammar, text)


def _given(n: int) -> list[GivenObject]:
    return [GivenObject(id=10 * k + 1, label="chair", center=(k % 7, k // 7 % 7, 0.5), size=(0.5, 0.5, 1)) for k in range(n)]


@pytest.mark.parametrize(
    "options",
    [
        {"max_objects": MAX_OBJECTS, "max_relationships": MAX_RELATIONSHIPS, "max_new_tokens": 120},
        {"objects": "max", "max_relationships": MAX_RELATIONSHIPS, "max_new_tokens": 60},
        {"max_objects": 2, "max_relationships": 2, "max_new_tokens": 65536},
        {"labels": [f"thing {k}" for k in range(MAX_LABELS)], "predicates": [f"rel {k}" for k in range(MAX_PREDICATES)],
         "max_objects": MAX_OBJECTS, "max_new_tokens": 120},
    ],
    ids=["objects+relationships", "given-objects", "max_new_tokens", "vocabularies"],
)
def test_every_limit_at_its_maximum_decodes(tiny_writer, options):
    if options.get("objects") == "max":
        options = options | {"objects": _given(MAX_OBJECTS)}
    opts = GenerateOptions(temperature=1.0, seed=1, **options)
    graph = tiny_writer.generate(point_cloud=random_room(0, n=200), options=opts)
    assert len(graph.objects) <= MAX_OBJECTS
    if opts.objects is not None:
        assert [o.id for o in graph.objects] == [o.id for o in opts.objects]
    for rel in graph.relationships:
        assert rel.subject != rel.object


def test_options_refuse_lists_past_their_limits():
    with pytest.raises(ValidationError, match="objects"):
        GenerateOptions(objects=_given(MAX_OBJECTS + 1))
    with pytest.raises(ValidationError, match="labels"):
        GenerateOptions(labels=[f"l{k}" for k in range(MAX_LABELS + 1)])
    schema = GenerateOptions.model_json_schema()["properties"]
    assert schema["objects"]["anyOf"][0]["maxItems"] == MAX_OBJECTS
