"""Typed training configuration (JSON file for ``graphwrit3r train --config``)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from graphwrit3r.model.checkpoint.config import check_known_keys


@dataclass
class TrainConfig:
    """One training run. Everything that changes results is here and saved beside the checkpoints."""

    out_dir: str = "runs/default"
    model_size: str = "default"  # "tiny" | "default" | "qwen2.5-0.5b" (see model/checkpoint/factory.py)
    init_from: str | None = None  # a checkpoint directory (ours or SpatialLM 1.1) to start from
    model_changes: dict = field(default_factory=dict)  # GraphWriterConfig edits (init_from's or a new model's), e.g. fine_tokens
    seed: int = 0
    steps: int = 4000
    batch_size: int = 4
    grad_accum: int = 1
    lr: float = 1e-3
    encoder_lr_scale: float = 1.0
    weight_decay: float = 0.01
    warmup_fraction: float = 0.03
    min_lr_fraction: float = 0.05
    grad_clip: float = 1.0
    bf16: bool = False  # autocast on CPU/GPU where it helps
    device: str = "auto"  # "auto" = CUDA when present, else CPU
    threads: int = 0  # torch intra-op threads; 0 keeps torch's default
    # modality dropout: drop the point cloud with p_drop_points (splat-only sample), else drop splats with p_drop_splats
    p_drop_points: float = 0.35
    p_drop_splats: float = 0.15
    alignment_alpha: float = 0.25
    lambda_nce: float = 1.0
    lambda_cos: float = 1.0
    lambda_mse: float = 1.0
    # weight of the per-cell class loss (needs a model with cell_class_head; model/training/cell_classes.py).
    # Not in the paper: dense labels that synthetic scans have, for a small model trained on a CPU.
    cell_class_weight: float = 0.0
    max_input_voxels: int = 24000
    max_target_tokens: int = 2048
    synth: dict = field(default_factory=dict)  # SynthConfig overrides
    data_dir: str | None = None  # train on a dataset directory instead of the endless generator
    first_scene: int = 0  # index of the first train-split scene; a continuation run sets it past what was seen
    eval_every: int = 250
    eval_scenes: int = 16  # held-out scenes (val split) for loss; the first few are also decoded and scored
    eval_decode_scenes: int = 8
    save_every: int = 250
    log_every: int = 10

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        check_known_keys(cls, data, "training config")
        return cls(**data)

    @classmethod
    def from_file(cls, path: str | Path) -> TrainConfig:
        return cls.from_dict(json.loads(Path(path).read_text()))
