"""The paper-style results table: one row per input modality, metrics in percent."""

from __future__ import annotations

import math
from collections.abc import Mapping

MODALITY_ORDER: tuple[str, ...] = ("pcd", "3dgs", "both")
_WIDTH = 7

# (group, column title, summary key)
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("Detection", "F1@.25", "f1@0.25"),
    ("Detection", "F1@.50", "f1@0.5"),
    ("Objects", "Acc", "label_acc"),
    ("Objects", "R@5", "obj_r@5"),
    ("Objects", "R@10", "obj_r@10"),
    ("Predicates", "R@3", "pred_r@3"),
    ("Predicates", "R@5", "pred_r@5"),
    ("Triplets", "R@50", "triplet_r@50"),
    ("Triplets", "R@100", "triplet_r@100"),
)


def format_percent(value: float | int | None) -> str:
    """A fraction as a percent with one decimal; missing (None or NaN) prints as ``-``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{100.0 * float(value):.1f}"


def format_table(summary_by_modality: Mapping[str, Mapping[str, float]]) -> str:
    """Render ``{"pcd": summary, "3dgs": summary, "both": summary}`` (any subset) as a text table.

    Rows follow pcd, 3dgs, both, then any other keys in the given order; a missing metric
    prints as ``-``.
    """
    names = [m for m in MODALITY_ORDER if m in summary_by_modality]
    names += [m for m in summary_by_modality if m not in MODALITY_ORDER]
    first = max([len("Modality"), *(len(n) for n in names)])
    groups: dict[str, list[tuple[str, str]]] = {}
    for group, title, key in COLUMNS:
        groups.setdefault(group, []).append((title, key))

    def segment(cells: list[str]) -> str:
        return "".join(f" {c:>{_WIDTH}}" for c in cells) + " |"

    group_line = " " * first + " |" + "".join(
        f"{g:^{len(cols) * (_WIDTH + 1) + 1}}|" for g, cols in groups.items()
    )
    header = f"{'Modality':<{first}} |" + "".join(segment([t for t, _ in cols]) for cols in groups.values())
    rule = "-" * first + "-+" + "".join("-" * (len(cols) * (_WIDTH + 1) + 1) + "+" for cols in groups.values())
    lines = [group_line, header, rule]
    for name in names:
        summary = summary_by_modality[name]
        lines.append(
            f"{name:<{first}} |"
            + "".join(segment([format_percent(summary.get(k)) for _, k in cols]) for cols in groups.values())
        )
    return "\n".join(lines)
