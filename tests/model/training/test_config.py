"""The shipped training configs load, and the default model's stages never draw a room twice."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import pytest

from graphwrit3r.model import training
from graphwrit3r.model.training import TrainConfig

CONFIG_DIR = Path(training.__file__).parent / "configs"
SHIPPED = sorted(CONFIG_DIR.glob("*.json"))


def _stages() -> list[TrainConfig]:
    """The default-cpu chain in training order: each stage's init_from is the previous stage's output."""
    configs = [TrainConfig.from_file(path) for path in SHIPPED if path.name.startswith("default-cpu")]
    by_init = {config.init_from: config for config in configs}
    assert len(by_init) == len(configs), "two stages start from the same checkpoint"
    chain = [by_init.pop(None)]
    while f"{chain[-1].out_dir}/last" in by_init:
        chain.append(by_init.pop(f"{chain[-1].out_dir}/last"))
    assert not by_init, f"stages not reachable from the first: {[c.out_dir for c in by_init.values()]}"
    return chain


@pytest.mark.parametrize("path", SHIPPED, ids=lambda path: path.name)
def test_every_shipped_config_loads_and_round_trips(path: Path) -> None:
    config = TrainConfig.from_file(path)
    assert TrainConfig.from_dict(config.to_dict()) == config  # from_file already refused unknown keys


# Stages stopped before their schedule ended, with the steps they ran (the model card's "steps" column);
# the next stage may start right after the rooms they actually drew.
STEPS_RUN = {"runs/default-cpu-v4-stage20-observed": 475}


def test_each_stage_starts_at_the_first_room_the_earlier_stages_did_not_see() -> None:
    chain = _stages()
    assert len(chain) >= 2
    for earlier, later in pairwise(chain):
        steps = STEPS_RUN.get(earlier.out_dir, earlier.steps)
        seen_until = earlier.first_scene + steps * earlier.batch_size * earlier.grad_accum
        assert later.first_scene == seen_until, f"{later.out_dir}: {later.first_scene}, not {seen_until}"
        assert later.seed != earlier.seed
