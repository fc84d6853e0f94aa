"""The project's import rule, enforced on the source: server -> model -> schemas, clients -> schemas.

Every ``import`` in every module counts, including imports inside functions and under
``TYPE_CHECKING``: a lazy import is still a dependency. The rules, each a (source, forbidden) pair:

* the inference core (``model`` outside ``training``/``synth``/``evaluation``/``query``) never
  imports training, synth, evaluation or query: those may be left out of a deployment;
* ``model/io`` (the readers) imports nothing else of the model, so ``graphwrit3r inspect`` and the
  clients' array uploads stay free of torch;
* ``model`` never imports ``server`` or ``clients``; ``clients`` never imports ``model`` or ``server``;
* ``schemas`` imports nothing of ours but itself.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "graphwrit3r"
FOLDERS = {"graphwrit3r": PACKAGE, "schemas": f"{PACKAGE}.schemas", "model": f"{PACKAGE}.model",
           "server": f"{PACKAGE}.server", "clients": f"{PACKAGE}.clients"}
APART = ("training", "synth", "evaluation", "query")


def layer(module: str) -> str | None:
    """The rule layer of one of our modules (None for third-party ones)."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        return None
    if len(parts) == 1 or parts[1] not in ("model", "schemas", "server", "clients"):
        return "umbrella"  # graphwrit3r/: the CLI and small process helpers
    if parts[1] != "model":
        return parts[1]
    if len(parts) > 2 and parts[2] == "io":
        return "model.io"
    if len(parts) > 2 and parts[2] in APART:
        return f"model.{parts[2]}"
    return "model.core"


FORBIDDEN: dict[str, tuple[str, ...]] = {
    "model.core": ("model.training", "model.synth", "model.evaluation", "model.query", "server", "clients"),
    "model.io": ("model.core", "model.training", "model.synth", "model.evaluation", "model.query", "server", "clients"),
    **{f"model.{apart}": ("server", "clients") for apart in APART},
    "clients": ("model.core", "model.io", *(f"model.{apart}" for apart in APART), "server"),
    "schemas": ("umbrella", "model.core", "model.io", *(f"model.{apart}" for apart in APART), "server", "clients"),
}


def module_name(path: Path, folder: Path, package: str) -> tuple[str, bool]:
    """Dotted name of a source file and whether it is a package's ``__init__``."""
    parts = list(path.relative_to(folder).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    return ".".join([package, *(parts[:-1] if is_package else parts)]), is_package


def imports_of(source: str, module: str, is_package: bool) -> Iterator[str]:
    """Absolute names of everything ``source`` imports, relative imports resolved against ``module``."""
    here = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                yield ".".join(base + ([node.module] if node.module else []))
            else:
                yield node.module or ""


def violations(edges: Iterable[tuple[str, str]]) -> list[str]:
    found = []
    for source, target in edges:
        src, dst = layer(source), layer(target)
        if src is not None and dst is not None and src != dst and dst in FORBIDDEN.get(src, ()):
            found.append(f"{source} ({src}) imports {target} ({dst})")
    return sorted(set(found))


def project_edges() -> list[tuple[str, str]]:
    edges = []
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            module, is_package = module_name(path, ROOT / folder, package)
            edges += [(module, target) for target in imports_of(path.read_text(), module, is_package)]
    return edges


def test_the_project_follows_its_import_rule():
    edges = project_edges()
    assert len({source for source, _ in edges}) > 150  # the walk really read the source tree
    assert ("graphwrit3r.model.graph_writer", "graphwrit3r.model.network") in edges
    assert violations(edges) == []


@pytest.mark.parametrize(("source", "code", "expected"), [
    ("graphwrit3r.model.generation.merging", "from graphwrit3r.model.evaluation.iou import box_iou", "model.evaluation"),
    ("graphwrit3r.model.io.clean", "from graphwrit3r.model.network import fuse", "model.core"),
    ("graphwrit3r.model.graph_writer", "def f():\n    import graphwrit3r.clients.sync_client", "clients"),
    ("graphwrit3r.clients.uploads", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                    "    from graphwrit3r.model.io.types import PointCloud", "model.io"),
    ("graphwrit3r.schemas.graph", "from graphwrit3r.progress import StageProgress", "umbrella"),
    ("graphwrit3r.model.generation.merging", "from ..training import trainer", "model.training"),
])
def test_each_rule_catches_its_violation(source, code, expected):
    edges = [(source, target) for target in imports_of(code, source, is_package=False)]
    found = violations(edges)
    assert len(found) == 1 and found[0].endswith(f"({expected})")


def test_allowed_directions_pass():
    edges = [
        ("graphwrit3r.server.jobs", "graphwrit3r.model.graph_writer"),
        ("graphwrit3r.model.graph_writer", "graphwrit3r.model.io.types"),
        ("graphwrit3r.model.training.trainer", "graphwrit3r.model.network"),
        ("graphwrit3r.clients.sync_client", "graphwrit3r.schemas.graph"),
        ("graphwrit3r.infer_cli", "graphwrit3r.clients.remote_infer"),
        ("graphwrit3r.schemas.export", "graphwrit3r.schemas.graph"),
    ]
    assert violations(edges) == []
