"""The shipped training configs load, and the default model's stages never draw a room twice."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import pytest

from graphwrit3r.model import training
from graphwrit3r.model.training import TrainConfig

CONFIG_DIR = Path(training.__file__).parent / "configs"
SHIPPED = sorted(CONFIG_DIR.glob("*.json"))


def _stages() -> tuple[list[TrainConfig], list[TrainConfig]]:
    """The default-cpu chain in training order (each stage's init_from is the previous stage's output),
    and the branches off it that were run but not continued (``NOT_CONTINUED``)."""
    configs = [TrainConfig.from_file(path) for path in SHIPPED if path.name.startswith("default-cpu")]
    branches = [config for config in configs if config.out_dir in NOT_CONTINUED]
    by_init = {config.init_from: config for config in configs if config.out_dir not in NOT_CONTINUED}
    assert len(by_init) + len(branches) == len(configs), "two stages start from the same checkpoint"
    chain = [by_init.pop(None)]
    while f"{chain[-1].out_dir}/last" in by_init:
        chain.append(by_init.pop(f"{chain[-1].out_dir}/last"))
    assert not by_init, f"stages not reachable from the first: {[c.out_dir for c in by_init.values()]}"
    assert {b.init_from for b in branches} <= {f"{c.out_dir}/last" for c in chain}, "a branch off no stage"
    return chain, branches


def _scenes_end(config: TrainConfig) -> int:
    """The first scene a stage did not draw."""
    steps = STEPS_RUN.get(config.out_dir, config.steps)
    return config.first_scene + steps * config.batch_size * config.grad_accum


@pytest.mark.parametrize("path", SHIPPED, ids=lambda path: path.name)
def test_every_shipped_config_loads_and_round_trips(path: Path) -> None:
    config = TrainConfig.from_file(path)
    assert TrainConfig.from_dict(config.to_dict()) == config  # from_file already refused unknown keys


# Stages stopped before their schedule ended, with the steps they ran (the model card's "steps" column);
# the next stage may start right after the rooms they actually drew.
STEPS_RUN = {"runs/default-cpu-v4-stage20-observed": 475, "runs/default-cpu-v4-stage22-corridors": 475}
# Stages run from a chain stage but not bundled: the next chain stage starts from the same checkpoint and
# after the rooms the branch drew too (the model card's "bundled: no" rows whose config is kept).
NOT_CONTINUED = {"runs/default-cpu-v4-stage22-corridors"}


def test_each_stage_starts_at_the_first_room_the_earlier_stages_did_not_see() -> None:
    chain, branches = _stages()
    assert len(chain) >= 2
    for earlier, later in pairwise(chain):
        off = [b for b in branches if b.init_from == f"{earlier.out_dir}/last"]
        for branch in off:
            assert branch.first_scene == _scenes_end(earlier), branch.out_dir
            assert branch.seed not in (earlier.seed, later.seed)
        seen_until = max(_scenes_end(config) for config in [earlier, *off])
        assert later.first_scene == seen_until, f"{later.out_dir}: {later.first_scene}, not {seen_until}"
        assert later.seed != earlier.seed
