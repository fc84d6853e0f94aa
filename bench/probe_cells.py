"""Linear probe on a checkpoint's 40 cm cell features: does the encoder tell a door from its wall?

Usage: ``python bench/probe_cells.py MODEL_DIR [--max-voxels N]``.

Encodes the point clouds of 48 validation-split rooms, fits one logistic regression per class on
the fine cells of the first 36 (multi-hot targets from the scan's own per-sample objects, as the
cell class loss uses) and prints the average precision on the other 12, with the class prior and,
for a checkpoint with a cell class head, the head's own AP. An analysis script, not a benchmark:
``make bench`` does not run it. scikit-learn is a dev dependency.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import average_precision_score

from graphwrit3r.model.checkpoint.store import load_checkpoint
from graphwrit3r.model.training.cell_classes import cell_class_targets
from graphwrit3r.model.training.data import make_sample, synthetic_scene

CLASSES = ("door", "window", "curtain", "picture", "chair", "bed", "plant", "book", "wall")
SYNTH = {"max_points": 30000, "max_splats": 30000, "rotate_probability": 0.0}


def cell_rows(model, tokenizer, index: int, max_voxels: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Features, multi-hot labels and head logits of one validation room's point-cloud cells."""
    c = model.config
    raw = synthetic_scene("val", index, SYNTH)
    sample = make_sample(raw, "pcd", tokenizer, c.bins, c.cell_size, max_voxels, index, 2048,
                         bin_margin=c.bin_origin_margin, class_names=list(c.trained_labels))
    cells = model.encode([sample.scene])[0].point
    targets = cell_class_targets(*sample.voxel_classes["point"], cells.voxel_cell, cells.detail.shape[0], len(c.trained_labels))
    head = model.cell_class_logits(cells).float().numpy() if c.cell_class_head else None
    return cells.detail.float().numpy(), targets.numpy(), head


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model")
    parser.add_argument("--max-voxels", type=int, default=None, help="voxel budget (default: the model's)")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model, tokenizer = load_checkpoint(args.model, device="cpu", dtype="float32")
    model.eval()
    names = list(model.config.trained_labels)
    with torch.no_grad():
        rows = [cell_rows(model, tokenizer, i, args.max_voxels or model.config.max_input_voxels) for i in range(48)]
    x_fit, y_fit = (np.concatenate([r[k] for r in rows[:36]]) for k in (0, 1))
    x_test, y_test = (np.concatenate([r[k] for r in rows[36:]]) for k in (0, 1))
    mean, std = x_fit.mean(0), x_fit.std(0) + 1e-6
    head_test = np.concatenate([r[2] for r in rows[36:]]) if rows[0][2] is not None else None
    print(f"{len(y_fit)} fit cells, {len(y_test)} test cells")
    for name in CLASSES:
        k = names.index(name)
        if y_fit[:, k].sum() < 3 or y_test[:, k].sum() < 1:
            print(f"{name:8s} too few cells")
            continue
        probe = LogisticRegression(max_iter=2000).fit((x_fit - mean) / std, y_fit[:, k])
        ap = average_precision_score(y_test[:, k], probe.predict_proba((x_test - mean) / std)[:, 1])
        line = f"{name:8s} probe AP {ap:.2f}  prior {y_test[:, k].mean():.3f}"
        if head_test is not None:
            line += f"  head AP {average_precision_score(y_test[:, k], head_test[:, k]):.2f}"
        print(line)


if __name__ == "__main__":
    main()
