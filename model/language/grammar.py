"""Lark grammars (llguidance) for the decoder's output language.

Decoding runs in two phases so that relationships can only name objects that were actually
decoded: phase one covers ``{"objects":[...],"relationships":[``; phase two, built once the
object ids are known, covers the relationships and the closing ``]}``. Object ids are forced to
0, 1, 2, ... in order, and each relationship's object excludes its subject (no self-loops).
Counts are bounded in the grammar itself, so the JSON always closes.

Bounded repetition is spelled as a balanced tree of rules, never as a chain: a chain as deep
as ``max_relationships`` overflows llguidance's stack (a segfault past ~1,800). The rule
nesting depth is O(log n) for every count, the relationships grammar has O(log n) rules, and
the per-subject "any object but me" sets are token ranges (or O(log n) interval rules when ids
are spelled as digits), so no limit the options allow makes a grammar deep or quadratic.

Every literal of the output language comes from its table (``schemas/decoder_language.py``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

from graphwrit3r.schemas.decoder_language import LANGUAGE, Language, Slot, SlotKind
from graphwrit3r.schemas.graph import LABEL_MAX_CHARS, PREDICATE_MAX_CHARS

FREE_TEXT = r'/[^"\\\x00-\x1f\x7f]{1,%d}/'


@dataclass(frozen=True)
class BinVocabulary:
    """How bin integers are spelled: one token each (token ids known) or as digit strings."""

    num_bins: int
    token_ids: tuple[int, ...] | None = None

    def rule(self) -> str:
        if self.token_ids is None:
            return r"/[0-9]|[1-9][0-9]{1,2}|1[01][0-9][0-9]|12[0-7][0-9]/" if self.num_bins == 1280 else r"/[0-9]+/"
        return _token_set(self.token_ids)

    def spells_as_tokens(self, ids: Sequence[int]) -> bool:
        return self.token_ids is not None and all(0 <= i < self.num_bins for i in ids)

    def id_rule(self, ids: Sequence[int]) -> str:
        """A rule matching exactly the integers in ``ids`` (all < num_bins when tokens are used)."""
        if self.spells_as_tokens(ids):
            return _token_set([self.token_ids[i] for i in ids])
        return " | ".join(_lit(str(i)) for i in ids)


def _token_set(token_ids: Sequence[int]) -> str:
    """``<[a-b,c,...]>``: runs of consecutive ids as ranges, so the text stays short."""
    ordered = sorted(set(token_ids))
    parts: list[str] = []
    start = prev = ordered[0]
    for t in [*ordered[1:], None]:
        if t is not None and t == prev + 1:
            prev = t
            continue
        parts.append(str(start) if start == prev else f"{start}-{prev}")
        if t is not None:
            start = prev = t
    return "<[" + ",".join(parts) + "]>"


def _lit(text: str) -> str:
    return json.dumps(text)


def _choice(values: Sequence[str] | None, max_chars: int) -> str:
    if values is None:
        return FREE_TEXT % max_chars
    return " | ".join(_lit(v) for v in sorted(set(values)))


class _Rules:
    """An ordered set of ``name: body`` lines, each name defined once."""

    def __init__(self) -> None:
        self.lines: dict[str, str] = {}

    def define(self, name: str, body: str) -> str:
        self.lines.setdefault(name, body)
        return name

    def text(self) -> str:
        return "\n".join(f"{name}: {body}" for name, body in self.lines.items()) + "\n"


def _object_prefixes(rules: _Rules, lo: int, hi: int) -> str:
    """Objects ``lo, lo+1, ..., j`` for any ``j`` in ``[lo, hi)``, comma-separated (depth log n)."""
    if hi - lo == 1:
        return f"obj{lo}"
    mid = (lo + hi) // 2
    left = _object_prefixes(rules, lo, mid)
    right = _object_prefixes(rules, mid, hi)
    return rules.define(f"pre{lo}_{hi}", f'{left} | {_object_run(rules, lo, mid)} "," {right}')


def _object_run(rules: _Rules, lo: int, hi: int) -> str:
    """All objects ``lo .. hi-1``, comma-separated."""
    if hi - lo == 1:
        return f"obj{lo}"
    mid = (lo + hi) // 2
    return rules.define(f"run{lo}_{hi}", f'{_object_run(rules, lo, mid)} "," {_object_run(rules, mid, hi)}')


def _slot_rule(slot: Slot) -> list[str]:
    """Grammar symbols of one slot's value: a string slot is its own rule (named by its field)."""
    if slot.kind == SlotKind.BINS:
        return ["bin", _lit(","), "bin", _lit(","), "bin"]
    if slot.kind == SlotKind.TEXT:
        return [slot.attribute]
    return ["bin"]


def _object_body(language: Language) -> str:
    """Everything of an object after its id, from the language table."""
    parts = []
    for slot, piece in zip(language.object_slots[1:], language.object_pieces[1:-1], strict=True):
        parts += [_lit(piece), *_slot_rule(slot)]
    return " ".join([*parts, _lit(language.object_pieces[-1])])


def objects_grammar(
    bins: BinVocabulary, max_objects: int, labels: Sequence[str] | None = None, language: Language = LANGUAGE
) -> str:
    """Phase one: the objects array, at most ``max_objects`` entries with ids 0..n-1 in order."""
    rules = _Rules()
    opening = _lit(language.graph_open) + (" objs? " if max_objects > 0 else " ") + _lit(language.relationships_open)
    rules.define("start", opening)
    label_slot = next(slot for slot in language.object_slots if slot.kind == SlotKind.TEXT)
    rules.define(label_slot.attribute, _choice(labels, LABEL_MAX_CHARS))
    rules.define("bin", bins.rule())
    rules.define("body", _object_body(language))
    for k in range(max_objects):
        rules.define(f"obj{k}", _lit(language.object_pieces[0]) + f" id{k} body")
        rules.define(f"id{k}", bins.id_rule([k]))
    if max_objects > 0:
        rules.define("objs", _object_prefixes(rules, 0, max_objects))
    return rules.text()


def _exactly(rules: _Rules, power: int) -> str:
    """Exactly ``2**power`` relationships, comma-separated."""
    if power == 0:
        return "rel"
    half = _exactly(rules, power - 1)
    return rules.define(f"exact{power}", f'{half} "," {half}')


def _up_to_power(rules: _Rules, power: int) -> str:
    """1 .. ``2**power`` relationships: up to half, or a full half then up to half more."""
    if power == 0:
        return "rel"
    half = _up_to_power(rules, power - 1)
    return rules.define(f"upto{power}", f'{half} | {_exactly(rules, power - 1)} "," {half}')


def _up_to(rules: _Rules, count: int) -> str:
    """1 .. ``count`` relationships: 2**k covers the low counts, the rest is a full 2**k then up to the remainder."""
    power = count.bit_length() - 1
    rest = count - (1 << power)
    if rest == 0:
        return _up_to_power(rules, power)
    return rules.define(
        f"rels{count}", f'{_up_to_power(rules, power)} | {_exactly(rules, power)} "," {_up_to(rules, rest)}'
    )


def _id_intervals(rules: _Rules, bins: BinVocabulary, ids: Sequence[int], lo: int, hi: int) -> str:
    """A rule for ``ids[lo:hi]``, split in halves (a segment tree, so any id range is O(log n) rules)."""
    if hi - lo <= 2:
        return rules.define(f"ids{lo}_{hi}", bins.id_rule(ids[lo:hi]))
    mid = (lo + hi) // 2
    left = _id_intervals(rules, bins, ids, lo, mid)
    right = _id_intervals(rules, bins, ids, mid, hi)
    return rules.define(f"ids{lo}_{hi}", f"{left} | {right}")


def _id_cover(ids: Sequence[int], lo: int, hi: int, want_lo: int, want_hi: int) -> list[str]:
    """Names of the segment-tree rules that together match ``ids[want_lo:want_hi]``."""
    if want_hi <= lo or hi <= want_lo or want_lo >= want_hi:
        return []
    if want_lo <= lo and hi <= want_hi:
        return [f"ids{lo}_{hi}"]
    if hi - lo <= 2:
        return [f"ids{i}_{i + 1}" for i in range(max(lo, want_lo), min(hi, want_hi))]
    mid = (lo + hi) // 2
    return _id_cover(ids, lo, mid, want_lo, want_hi) + _id_cover(ids, mid, hi, want_lo, want_hi)


def _not_self(rules: _Rules, bins: BinVocabulary, ids: Sequence[int], index: int) -> str:
    """Every id but ``ids[index]``: one token set, or a few interval rules for digit-spelled ids."""
    others = [*ids[:index], *ids[index + 1 :]]
    if bins.spells_as_tokens(ids):
        return bins.id_rule(others)
    parts = _id_cover(ids, 0, len(ids), 0, index) + _id_cover(ids, 0, len(ids), index + 1, len(ids))
    for name in parts:
        if name not in rules.lines:
            lo, hi = (int(x) for x in name[3:].split("_"))
            rules.define(name, bins.id_rule(ids[lo:hi]))
    return " | ".join(parts)


def relationships_grammar(
    bins: BinVocabulary, object_ids: Sequence[int], max_relationships: int, predicates: Sequence[str] | None = None,
    language: Language = LANGUAGE,
) -> str:
    """Phase two: relationships among ``object_ids`` (no self-loops), then ``]}``."""
    ids = sorted(set(object_ids))
    can_relate = len(ids) >= 2 and max_relationships > 0
    rules = _Rules()
    if not can_relate:
        rules.define("start", _lit(language.graph_close))
        return rules.text()
    rules.define("start", "rels? " + _lit(language.graph_close))
    predicate = language.relationship_slots[1].attribute
    opening, before_predicate, before_object, closing = language.relationship_pieces
    rules.define(predicate, _choice(predicates, PREDICATE_MAX_CHARS))
    if not bins.spells_as_tokens(ids):
        _id_intervals(rules, bins, ids, 0, len(ids))
    subject_rules = []
    for index, s in enumerate(ids):
        not_self = rules.define(f"notself{s}", _not_self(rules, bins, ids, index))
        rules.define(
            f"edge{s}",
            f"{bins.id_rule([s])} " + _lit(before_predicate) + f" {predicate} " + _lit(before_object) + f" {not_self} "
            + _lit(closing),
        )
        subject_rules.append(f"edge{s}")
    rules.define("rel", _lit(opening) + " (" + " | ".join(subject_rules) + ")")
    rules.define("rels", _up_to(rules, max_relationships))
    return rules.text()
