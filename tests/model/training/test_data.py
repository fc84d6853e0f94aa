"""The background sample stream: batches arrive in step order, errors surface, close() leaves no thread running."""

from __future__ import annotations

import time

import pytest

from graphwrit3r.model.training.data import SampleStream


def test_stream_yields_batches_in_step_order_from_the_start_step():
    stream = SampleStream(lambda step: [step], start_step=5)
    batches = []
    for batch in stream:
        batches.append(batch)
        if len(batches) == 4:
            break
    stream.close()
    assert batches == [[5], [6], [7], [8]]


def test_an_error_in_the_producer_reaches_the_consumer():
    def make_batch(step: int) -> list:
        if step == 2:
            raise ValueError("bad scene 2")
        return [step]

    stream = SampleStream(make_batch, start_step=0)
    with pytest.raises(ValueError, match="bad scene 2"):
        for _ in stream:
            pass
    stream.close()


def test_close_waits_for_a_producer_that_is_mid_batch():
    def slow_batch(step: int) -> list:
        time.sleep(0.3)
        return [step]

    stream = SampleStream(slow_batch, start_step=0, prefetch=1)
    next(iter(stream))
    stream.close()
    assert not stream._thread.is_alive()
