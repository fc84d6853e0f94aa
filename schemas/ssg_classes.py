"""3RScan / 3DSSG class ids per label (``global_id``, ``nyu40``, ``eigen13``, ``rio27``) for the 3DSSG export.

The table is ``vocab/3dssg_class_mapping.csv``; ``vocab/3dssg_class_mapping.md`` says where its
numbers come from and how far they can be trusted.
"""

from __future__ import annotations

import colorsys
import csv
import io
from dataclasses import dataclass
from functools import cache
from importlib import resources

MAPPING_FILE = "3dssg_class_mapping.csv"
GOLDEN_RATIO = 0.618033988749895


@dataclass(frozen=True)
class ClassIds:
    """The ids 3RScan's ``objects.json`` stores per object (as strings there, ints here)."""

    global_id: int
    nyu40: int
    eigen13: int
    rio27: int


UNMAPPED = ClassIds(0, 0, 0, 0)


def _key(label: str) -> str:
    return " ".join(label.replace("_", " ").lower().split())


@cache
def class_mapping() -> dict[str, ClassIds]:
    text = resources.files("graphwrit3r.schemas").joinpath("vocab", MAPPING_FILE).read_text(encoding="utf-8")
    rows = csv.DictReader(io.StringIO(text))
    return {
        _key(row["label"]): ClassIds(int(row["global_id"]), int(row["nyu40"]), int(row["eigen13"]), int(row["rio27"]))
        for row in rows
    }


def class_ids(label: str) -> ClassIds:
    """The label's ids; every id 0 when the label is not one of the 3DSSG classes."""
    return class_mapping().get(_key(label), UNMAPPED)


def instance_color(index: int) -> str:
    """A ``#rrggbb`` colour per object instance (3RScan's ``ply_color``), well apart for neighbours in order."""
    r, g, b = colorsys.hsv_to_rgb((index * GOLDEN_RATIO) % 1.0, 0.6, 0.9)
    return f"#{round(r * 255):02x}{round(g * 255):02x}{round(b * 255):02x}"
