"""The output language is spelled once: a changed table changes the grammar, regexes, writer, parser and tokenizer."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from tokenizers import Tokenizer

from graphwrit3r.model.checkpoint.store import default_model_dir
from graphwrit3r.model.language import codec
from graphwrit3r.model.language.grammar import objects_grammar, relationships_grammar
from graphwrit3r.model.language.tokenizer import JSON_PIECES, build_tokenizer
from graphwrit3r.schemas.decoder_language import (
    LANGUAGE,
    BinnedObject,
    BinnedRelationship,
    BinnedSceneGraph,
    Language,
    Slot,
    SlotKind,
)

from .conftest import accepts

GRAPH = BinnedSceneGraph(
    objects=[BinnedObject(id=0, label="floor lamp", center=(1, 2, 3), size=(4, 5, 6), yaw=7),
             BinnedObject(id=1, label="desk", center=(10, 20, 30), size=(40, 50, 60), yaw=1279)],
    relationships=[BinnedRelationship(subject=1, predicate="next to", object=0)],
)

# Two keys renamed and two object slots swapped: every derived spelling must follow.
CHANGED = replace(
    LANGUAGE,
    relationships_key="edges",
    object_slots=(Slot("id", "id", SlotKind.ID), Slot("label", "name", SlotKind.TEXT),
                  Slot("size", "size", SlotKind.BINS), Slot("center", "center", SlotKind.BINS),
                  Slot("yaw", "yaw", SlotKind.BIN)),
)


def _split(text: str, language: Language) -> tuple[str, str]:
    """The objects phase (through the relationships opening) and the relationships phase."""
    cut = text.index(language.relationships_open) + len(language.relationships_open)
    return text[:cut], text[cut:]


def test_the_bundled_tokenizer_holds_the_tables_pieces_in_order():
    """The bundled model was trained on these pieces: each is one token, added in the table's order."""
    assert LANGUAGE.token_pieces() == JSON_PIECES
    vocab = Tokenizer.from_file(str(default_model_dir() / "tokenizer.json")).get_vocab()
    ids = [vocab[piece] for piece in JSON_PIECES]
    added = [i for piece, i in zip(JSON_PIECES, ids, strict=True) if len(piece) > 1]  # 1-char pieces were bytes
    assert added == list(range(added[0], added[0] + len(added)))


def test_strings_with_escapes_round_trip():
    graph = GRAPH.model_copy(update={"objects": [GRAPH.objects[0].model_copy(update={"label": 'a "b" \\ c\n'})]})
    text = codec.binned_to_text(graph)
    assert json.loads(text)["objects"][0]["label"] == 'a "b" \\ c\n'
    assert codec.parse_object(codec.OBJECT_PATTERN.search(text)) == graph.objects[0]


@pytest.mark.parametrize("language", [LANGUAGE, CHANGED], ids=["default", "changed"])
def test_writer_grammar_regex_and_parser_agree_on_one_table(gtok, language):
    text = codec.binned_to_text(GRAPH, language)
    assert json.loads(text)[language.objects_key][0][language.object_slots[1].key] == GRAPH.objects[0].label
    objects_part, relationships_part = _split(text, language)
    assert accepts(gtok, objects_grammar(gtok.bins, 2, language=language), objects_part)
    assert accepts(gtok, relationships_grammar(gtok.bins, [0, 1], 1, language=language), relationships_part)
    objects = [codec.parse_object(m, language) for m in codec.object_pattern(language).finditer(text)]
    relationships = [codec.parse_relationship(m, language) for m in codec.relationship_pattern(language).finditer(text)]
    assert objects == GRAPH.objects and relationships == GRAPH.relationships


def test_a_changed_table_changes_every_spelling(gtok):
    old_text, new_text = codec.binned_to_text(GRAPH), codec.binned_to_text(GRAPH, CHANGED)
    assert '"name":"desk"' in new_text and '"label"' not in new_text and '"edges":[' in new_text
    assert new_text.index('"size"') < new_text.index('"center"')
    # the default spelling is rejected by the changed grammar and regexes, and the other way round
    assert not accepts(gtok, objects_grammar(gtok.bins, 2, language=CHANGED), _split(old_text, LANGUAGE)[0])
    assert not accepts(gtok, objects_grammar(gtok.bins, 2), _split(new_text, CHANGED)[0])
    assert codec.object_pattern(CHANGED).search(old_text) is None
    assert codec.object_pattern().search(new_text) is None
    pieces = CHANGED.token_pieces()
    assert ',"name":"' in pieces and '}],"edges":[' in pieces and ',"label":"' not in pieces
    tokenizer = build_tokenizer(["desk"], language=CHANGED)
    for piece in pieces:
        assert len(tokenizer.encode(piece, add_special_tokens=False)) == 1, piece


def test_the_table_must_name_the_binned_models_fields_in_their_shape():
    with pytest.raises(ValueError):
        Language(object_slots=(Slot("label", "label", SlotKind.TEXT), Slot("id", "id", SlotKind.ID)))
    with pytest.raises(ValueError):
        Language(relationship_slots=(Slot("subject", "subject", SlotKind.ID), Slot("object", "object", SlotKind.ID)))
