import pytest

from graphwrit3r.cli import main
from graphwrit3r.model.training import allocator, trainer


class RecordingTrainer:
    """Stands in for the real trainer: records the config the CLI built."""

    configs: list = []

    def __init__(self, config) -> None:
        self.configs.append(config)

    def train(self) -> dict:
        return {"step": self.configs[-1].steps}


@pytest.fixture
def recorded(monkeypatch):
    calls: list[str] = []
    RecordingTrainer.configs = []
    monkeypatch.setattr(trainer, "Trainer", RecordingTrainer)
    monkeypatch.setattr(allocator, "keep_freed_memory", lambda: calls.append("tuned") or True)
    return calls


def test_train_cli_applies_overrides_and_tunes_malloc(recorded, tmp_path, capsys):
    argv = ["train", "--set", "steps=7", "--set", 'synth={"max_points": 25000}', "--out", str(tmp_path)]
    assert main(argv) == 0
    config = RecordingTrainer.configs[-1]
    assert (config.steps, config.out_dir, config.synth["max_points"]) == (7, str(tmp_path), 25000)
    assert recorded == ["tuned"] and '"step": 7' in capsys.readouterr().out


def test_train_cli_can_keep_the_default_malloc(recorded, tmp_path):
    assert main(["train", "--set", "steps=3", "--out", str(tmp_path), "--default-malloc"]) == 0
    assert recorded == [] and RecordingTrainer.configs[-1].steps == 3
