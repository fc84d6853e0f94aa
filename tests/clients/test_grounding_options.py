"""Grounding options through the real server process and the Python client."""

from __future__ import annotations

from pathlib import Path

from graphwrit3r.clients import GraphWriterClient
from graphwrit3r.schemas import Grounding

from .conftest import FAST_OPTIONS


def test_grounding_scores_reach_the_client_and_off_turns_them_off(client: GraphWriterClient, sample_scan: Path) -> None:
    scored = client.generate_blocking(sample_scan.read_bytes(), options=FAST_OPTIONS)
    assert all(o.evidence is not None and o.evidence_detail for o in scored.objects)
    off = client.generate_blocking(sample_scan.read_bytes(), options=FAST_OPTIONS.model_copy(update={"grounding": Grounding.OFF}))
    assert [o.id for o in off.objects] == [o.id for o in scored.objects]
    assert all(o.evidence is None for o in off.objects) and "ground" not in off.timings_ms
    strict = client.generate_blocking(sample_scan.read_bytes(), options=FAST_OPTIONS.model_copy(update={"min_evidence": 0.4}))
    assert all(o.evidence >= 0.4 for o in strict.objects)
    assert {o.id for o in strict.objects} == {o.id for o in scored.objects if o.evidence >= 0.4}
