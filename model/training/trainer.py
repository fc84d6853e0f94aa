"""The training loop: AdamW, cosine schedule with warm-up, accumulation, resumable, logged.

Resuming: ``out_dir/last/`` holds the newest checkpoint (a normal model directory) and
``out_dir/trainer_state.pt`` the optimizer, step and RNG state; starting the same command again
continues from there. ``out_dir/best/`` keeps the checkpoint with the lowest held-out loss.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from graphwrit3r.memory import release_free_memory
from graphwrit3r.model.checkpoint.factory import new_model
from graphwrit3r.model.checkpoint.store import load_checkpoint, resolve_device, save_checkpoint
from graphwrit3r.model.language.prompt import PromptBuilder
from graphwrit3r.model.network import GraphWriterModel, token_alignment_pairs
from graphwrit3r.model.synth import SynthConfig
from graphwrit3r.model.training.cell_classes import cell_class_targets
from graphwrit3r.model.training.config import TrainConfig
from graphwrit3r.model.training.data import (
    RawScene,
    Sample,
    SampleStream,
    choose_modality,
    dataset_scenes,
    load_dataset_scene,
    make_sample,
    synthetic_scene,
)
from graphwrit3r.model.training.losses import (
    AlignmentWeights,
    cell_class_loss,
    token_alignment_alpha,
    token_alignment_loss,
)

IGNORE = -100


def lr_factor(step: int, total: int, warmup_fraction: float, min_fraction: float) -> float:
    """Linear warm-up, then cosine decay to ``min_fraction`` of the peak."""
    warmup = max(1, int(total * warmup_fraction))
    if step < warmup:
        return (step + 1) / warmup
    progress = min(1.0, (step - warmup) / max(1, total - warmup))
    return min_fraction + (1 - min_fraction) * 0.5 * (1 + math.cos(math.pi * progress))


class Trainer:
    def __init__(self, config: TrainConfig) -> None:
        self.cfg = config
        self.out = Path(config.out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        if config.threads:
            torch.set_num_threads(config.threads)
        self.step = 0
        resume = (self.out / "trainer_state.pt").exists() and (self.out / "last").is_dir()
        if resume:
            self.model, self.tokenizer = load_checkpoint(self.out / "last", device="cpu", dtype="float32")
        elif config.init_from:
            self.model, self.tokenizer = load_checkpoint(
                config.init_from, device="cpu", dtype="float32", config_changes=config.model_changes
            )
        else:
            self.model, self.tokenizer = new_model(
                config.model_size, seed=config.seed, max_input_voxels=config.max_input_voxels, **config.model_changes
            )
        if config.cell_class_weight > 0 and not self.model.config.cell_class_head:
            raise ValueError("cell_class_weight needs a model with a cell class head (model_changes: cell_class_head)")
        self.model.config.training = _training_record(config, self.model.config.training, resumed=resume)
        self.device = resolve_device(config.device)
        self.model.to(self.device).train()
        self.prompt = PromptBuilder(self.tokenizer, self.model.config.prompt)
        self.optimizer = self._optimizer()
        self.best_val = float("inf")
        if resume:
            state = torch.load(self.out / "trainer_state.pt", weights_only=False, map_location=self.device)
            self.optimizer.load_state_dict(state["optimizer"])
            self.step = state["step"]
            self.best_val = state.get("best_val", float("inf"))
        self.align_weights = AlignmentWeights(config.lambda_nce, config.lambda_cos, config.lambda_mse)
        self._dataset = dataset_scenes(config.data_dir) if config.data_dir else None
        self._val: list[Sample] | None = None
        self._writer = None  # built on the first decoded evaluation (it wraps the training model)

    def _optimizer(self) -> torch.optim.Optimizer:
        encoder, rest = [], []
        for name, param in self.model.named_parameters():
            (encoder if name.startswith(("point_backbone.", "splat_backbone.")) else rest).append(param)
        groups = [
            {"params": rest, "lr": self.cfg.lr},
            {"params": encoder, "lr": self.cfg.lr * self.cfg.encoder_lr_scale},
        ]
        for group in groups:
            group["initial_lr"] = group["lr"]
        return torch.optim.AdamW(groups, weight_decay=self.cfg.weight_decay, betas=(0.9, 0.95))

    # --- data ----------------------------------------------------------------------------------

    def _raw(self, split: str, index: int, modality: str = "both") -> RawScene:
        if self._dataset is not None:
            return load_dataset_scene(self._dataset[index % len(self._dataset)])
        # Generating only the modality the sample keeps saves up to half the generator's time.
        skip = {"pcd": {"make_gaussians": False}, "3dgs": {"make_point_cloud": False}}.get(modality, {})
        return synthetic_scene(split, index, self.cfg.synth | skip)

    def _sample(self, raw: RawScene, modality: str, seed: int) -> Sample:
        c = self.model.config
        return make_sample(
            raw, modality, self.tokenizer, c.bins, c.cell_size, self.cfg.max_input_voxels, seed, self.cfg.max_target_tokens,
            bin_margin=c.bin_origin_margin, class_names=c.trained_labels if self.cfg.cell_class_weight > 0 else None,
            framing=c.framing,
        )

    def make_batch(self, step: int) -> list[Sample]:
        rng = np.random.default_rng([self.cfg.seed, step])
        batch = []
        per_step = self.cfg.batch_size * self.cfg.grad_accum
        for i in range(per_step):
            index = self.cfg.first_scene + step * per_step + i
            modality = choose_modality(rng, self.cfg.p_drop_points, self.cfg.p_drop_splats)
            raw = self._raw("train", index, modality)
            batch.append(self._sample(raw, modality, seed=int(rng.integers(2**31))))
        return batch

    def validation_samples(self) -> list[Sample]:
        if self._val is None:
            self._val = [self._sample(self._raw("val", i, "pcd"), "pcd", seed=i) for i in range(self.cfg.eval_scenes)]
        return self._val

    # --- loss ----------------------------------------------------------------------------------

    def batch_loss(self, samples: list[Sample], step: int) -> dict[str, torch.Tensor]:
        model: GraphWriterModel = self.model
        encoded = model.encode([s.scene for s in samples])
        embed = model.llm.get_input_embeddings()
        sequences, labels = [], []
        for sample, enc in zip(samples, encoded, strict=True):
            prompt = self.prompt.embeds(model, model.project(enc))
            target = torch.tensor(sample.target_ids, dtype=torch.long, device=self.device)
            sequences.append(torch.cat([prompt, embed(target)], dim=0))
            labels.append(torch.cat([torch.full((prompt.shape[0],), IGNORE, dtype=torch.long, device=self.device), target]))
        longest = max(s.shape[0] for s in sequences)
        hidden = sequences[0].shape[1]
        inputs = sequences[0].new_zeros((len(samples), longest, hidden))
        label_batch = torch.full((len(samples), longest), IGNORE, dtype=torch.long, device=self.device)
        mask = torch.zeros((len(samples), longest), dtype=torch.long, device=self.device)
        for i, (seq, lab) in enumerate(zip(sequences, labels, strict=True)):
            inputs[i, : seq.shape[0]] = seq
            label_batch[i, : lab.shape[0]] = lab
            mask[i, : seq.shape[0]] = 1
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.cfg.bf16):
            out = model.llm(inputs_embeds=inputs, attention_mask=mask, labels=label_batch)
        losses = {"ce": out.loss}
        alpha = token_alignment_alpha(step, self.cfg.steps, self.cfg.alignment_alpha)
        align_terms = [] if alpha <= 0 else [
            token_alignment_loss(*pairs, self.align_weights) for enc in encoded if (pairs := token_alignment_pairs(enc)) is not None
        ]
        if align_terms:
            for key in ("nce", "cosine", "mse", "total"):
                losses[f"align_{key}"] = torch.stack([t[key] for t in align_terms]).mean()
            losses["total"] = out.loss + alpha * losses["align_total"]
        else:
            losses["total"] = out.loss
        if self.cfg.cell_class_weight > 0 and (class_terms := self._cell_class_terms(samples, encoded)):
            losses["cell_class"] = torch.stack(class_terms).mean()
            losses["total"] = losses["total"] + self.cfg.cell_class_weight * losses["cell_class"]
        losses["target_tokens"] = torch.tensor(float(sum(len(s.target_ids) for s in samples)))
        return losses

    def _cell_class_terms(self, samples: list[Sample], encoded: list) -> list[torch.Tensor]:
        """The cell class loss of every labelled encoder input of the batch (point and splat separately)."""
        model: GraphWriterModel = self.model
        terms = []
        for sample, enc in zip(samples, encoded, strict=True):
            for key, cells in (("point", enc.point), ("splat", enc.splat)):
                if cells is None or key not in sample.voxel_classes:
                    continue
                logits = model.cell_class_logits(cells)
                targets = cell_class_targets(*sample.voxel_classes[key], cells.voxel_cell, *logits.shape)
                terms.append(cell_class_loss(logits, targets))
        return terms

    # --- evaluation ----------------------------------------------------------------------------

    @torch.no_grad()
    def evaluate(self) -> dict[str, float]:
        self.model.eval()
        samples = self.validation_samples()
        losses = [self.batch_loss([s], self.step) for s in samples]
        metrics = {"val_loss": float(np.mean([float(x["ce"]) for x in losses]))}
        if any("cell_class" in x for x in losses):
            metrics["val_cell_class"] = float(np.mean([float(x["cell_class"]) for x in losses if "cell_class" in x]))
        metrics.update(self._scan_usage(samples))
        metrics.update(self._decode_scores(samples[: self.cfg.eval_decode_scenes]))
        self.model.train()
        return metrics

    @torch.no_grad()
    def _scan_usage(self, samples: list[Sample]) -> dict[str, float]:
        """Whether the decoder reads the scan at all.

        ``val_loss_swapped``: held-out loss when each scene gets another scene's scan tokens (equal
        to ``val_loss`` for a decoder that ignores the scan). ``val_token_spread``: how much the
        projected scan tokens differ within a scene relative to their size (near 0 = all alike).
        """
        if len(samples) < 2:
            return {}
        # The voxel labels belong to the scan, so they travel with it (another room has other voxels).
        others = samples[1:] + samples[:1]
        swapped = [replace(s, scene=o.scene, voxel_classes=o.voxel_classes) for s, o in zip(samples, others, strict=True)]
        spreads = []
        for enc in self.model.encode([s.scene for s in samples]):
            projected = self.model.project(enc).float()
            spreads.append(float(projected.std(dim=0).mean() / projected.pow(2).mean().sqrt().clamp_min(1e-12)))
        return {
            "val_loss_swapped": float(np.mean([float(self.batch_loss([s], self.step)["ce"]) for s in swapped])),
            "val_token_spread": float(np.mean(spreads)),
        }

    def _decode_scores(self, samples: list[Sample]) -> dict[str, float]:
        if not samples:
            return {}
        from graphwrit3r.model.evaluation import score_scene, summarize
        from graphwrit3r.model.graph_writer import GraphWriter

        if self._writer is None:
            self._writer = GraphWriter(self.model, self.tokenizer)
        writer = self._writer
        scores = []
        for index in range(len(samples)):  # samples are val scenes 0..n-1 (see validation_samples)
            raw = self._raw("val", index, "pcd")
            pred = writer.generate(point_cloud=raw.point_cloud, options={"max_new_tokens": self.cfg.max_target_tokens})
            scores.append(score_scene(pred, raw.graph))
        return {f"val_{k}": float(v) for k, v in summarize(scores).items()}

    # --- checkpoints ---------------------------------------------------------------------------

    def save(self, val_loss: float | None = None) -> None:
        tmp = self.out / "last.tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        save_checkpoint(self.model, self.tokenizer, tmp)
        if (self.out / "last").exists():
            shutil.rmtree(self.out / "last")
        tmp.rename(self.out / "last")
        state = {"optimizer": self.optimizer.state_dict(), "step": self.step, "best_val": self.best_val}
        torch.save(state, self.out / "trainer_state.tmp")
        (self.out / "trainer_state.tmp").replace(self.out / "trainer_state.pt")
        if val_loss is not None and val_loss < self.best_val:
            self.best_val = val_loss
            if (self.out / "best").exists():
                shutil.rmtree(self.out / "best")
            shutil.copytree(self.out / "last", self.out / "best")

    def _log(self, record: dict) -> None:
        with (self.out / "metrics.jsonl").open("a") as f:
            f.write(json.dumps(record) + "\n")

    # --- loop ----------------------------------------------------------------------------------

    def train(self) -> dict[str, float]:
        cfg = self.cfg
        (self.out / "train_config.json").write_text(json.dumps(cfg.to_dict(), indent=1))
        stream = SampleStream(self.make_batch, start_step=self.step)
        bar = tqdm(total=cfg.steps, initial=self.step, desc="train", dynamic_ncols=True)
        last: dict[str, float] = {}
        window_tokens, window_start = 0.0, time.perf_counter()
        try:
            for batch in stream:
                if self.step >= cfg.steps:
                    break
                factor = lr_factor(self.step, cfg.steps, cfg.warmup_fraction, cfg.min_lr_fraction)
                for group in self.optimizer.param_groups:
                    group["lr"] = group["initial_lr"] * factor
                self.optimizer.zero_grad(set_to_none=True)
                totals: dict[str, float] = {}
                for k in range(cfg.grad_accum):
                    chunk = batch[k * cfg.batch_size : (k + 1) * cfg.batch_size]
                    losses = self.batch_loss(chunk, self.step)
                    (losses["total"] / cfg.grad_accum).backward()
                    for key, value in losses.items():
                        totals[key] = totals.get(key, 0.0) + float(value.detach()) / (1 if key == "target_tokens" else cfg.grad_accum)
                grad_norm = torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.grad_clip)
                self.optimizer.step()
                self.step += 1
                window_tokens += totals["target_tokens"]
                elapsed = time.perf_counter() - window_start
                bar.update(1)
                bar.set_postfix(loss=f"{totals['ce']:.3f}", tok_s=f"{window_tokens / max(elapsed, 1e-9):.0f}")
                if self.step % cfg.log_every == 0:
                    record = {"step": self.step, "lr": cfg.lr * factor, "grad_norm": float(grad_norm), "time": time.time(),
                              "tokens_per_s": window_tokens / max(elapsed, 1e-9)} | totals
                    self._log(record)
                    window_tokens, window_start = 0.0, time.perf_counter()
                val = None
                if self.step % cfg.eval_every == 0 or self.step == cfg.steps:
                    last = self.evaluate()
                    val = last["val_loss"]
                    self._log({"step": self.step, "time": time.time()} | last)
                    bar.write(f"step {self.step}: " + ", ".join(f"{k}={v:.4f}" for k, v in last.items()))
                if self.step % cfg.save_every == 0 or self.step == cfg.steps or val is not None:
                    self.save(val)
                    release_free_memory()
        finally:
            stream.close()
            bar.close()
        return last


def _training_record(config: TrainConfig, loaded: dict | None, resumed: bool) -> dict:
    """The provenance saved in the checkpoint: this run's config plus, for a continuation, the runs before it."""
    loaded = loaded or {}
    if resumed:
        earlier = loaded.get("started_from")  # same run: keep its history, take the (possibly edited) config
    elif config.init_from:
        earlier = loaded or None  # the checkpoint we start from, with its own history nested inside
    else:
        earlier = None
    generator = {} if config.data_dir else {"generator_version": SynthConfig(**config.synth).generator_version}
    return {"config": config.to_dict()} | generator | ({"started_from": earlier} if earlier else {})
