"""The progress display of ``graphwrit3r infer``, in-process and remote: stages, then objects as decoded.

The bar's total is the work the run really has, its stages, not the token cap (a room rarely
uses a tenth of ``max_new_tokens``, so a token bar stops early with a wrong ETA). During
decoding each object is printed as it closes, above the bar, with the running counts on it.
It writes to stderr only, and only when stderr is a terminal, so pipes and logs stay clean.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from typing import Any, TextIO

LOCAL_STAGES = ("read", "load", "voxelize", "encode", "decode", "relate")
REMOTE_STAGES = ("upload", "queued", "read", "voxelize", "encode", "decode", "relate")


def stages_for(base: Sequence[str], relation_pass_separate: bool) -> tuple[str, ...]:
    """``base`` without ``relate`` when the relationships are decoded with the objects (no own pass)."""
    return tuple(s for s in base if relation_pass_separate or s != "relate")


class StageProgress:
    """A tqdm bar over named stages; ``feed(kind, data)`` takes the model's or the server's events."""

    def __init__(self, stages: Sequence[str], *, enabled: bool | None = None, stream: TextIO | None = None) -> None:
        from tqdm import tqdm

        self.stages = tuple(stages)
        self.stream = stream or sys.stderr
        self.enabled = _isatty(self.stream) if enabled is None else enabled
        self.objects = 0
        self.relationships = 0
        self._done = 0
        self._bar = tqdm(
            total=len(self.stages), desc=self.stages[0] if self.stages else "", unit="stage", disable=not self.enabled,
            file=self.stream, leave=False, **_size_arguments(self.stream), bar_format="{desc:<9} {bar} {n_fmt}/{total_fmt} stages "
            "[{elapsed}{postfix}]",
        )

    def stage(self, name: str) -> None:
        """Mark ``name`` as the running stage (the earlier ones count as done)."""
        if name in self.stages:
            self._done = max(self._done, self.stages.index(name))
        self._bar.set_description_str(name, refresh=False)
        self._bar.n = self._done
        self._bar.refresh()

    def object(self, obj: Mapping[str, Any]) -> None:
        self.objects += 1
        if self.enabled:
            self._bar.write(f"  object #{obj.get('id', '?')} {obj.get('label', '?')}", file=self.stream)
        self._counts()

    def relationship(self) -> None:
        self.relationships += 1
        self._counts()

    def feed(self, kind: str, data: Mapping[str, Any]) -> None:
        """One event: ``stage`` / ``status`` / ``object`` / ``relationship`` (others are ignored)."""
        if kind == "stage" and data.get("stage"):
            self.stage(str(data["stage"]))
        elif kind == "status" and data.get("status") in self.stages:
            self.stage(str(data["status"]))
        elif kind == "object":
            self.object(data.get("object") or {})
        elif kind == "relationship":
            self.relationship()

    def close(self) -> None:
        self._bar.close()

    def _counts(self) -> None:
        self._bar.set_postfix_str(f"{self.objects} objects, {self.relationships} relationships", refresh=True)


def _size_arguments(stream: TextIO) -> dict[str, Any]:
    """Follow the terminal's size; a terminal that reports 0 x 0 (a bare pseudo-terminal) gets 80 x 24,
    since tqdm draws nothing on a terminal with no rows."""
    try:
        if os.get_terminal_size(stream.fileno()).lines > 0:
            return {"dynamic_ncols": True}
    except (AttributeError, ValueError, OSError):
        pass
    return {"ncols": 80, "nrows": 24}


def _isatty(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
