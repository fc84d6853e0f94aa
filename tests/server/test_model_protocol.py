"""How the server reads a model: the default batch size follows the device it runs on."""

from __future__ import annotations

from types import SimpleNamespace

import torch

from graphwrit3r.server.model_protocol import GPU_BATCH, batch_limit


def test_batch_limit_defaults_to_one_on_cpu_and_obeys_the_setting():
    def on(device: str) -> SimpleNamespace:  # a GraphWriter's shape: .model.device
        return SimpleNamespace(model=SimpleNamespace(device=torch.device(device)))

    assert batch_limit(on("cpu"), None) == 1
    assert batch_limit(on("cuda"), None) == GPU_BATCH
    assert batch_limit(on("meta"), None) == GPU_BATCH
    assert batch_limit(object(), None) == 1  # a model that does not say where it runs
    assert batch_limit(on("cpu"), 6) == 6
