"""The user docs stay usable: the README is short and names the set-up commands and every runtime
licence, and no relative link in the README, docs/ or the model card points at a missing file or heading."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MODEL_CARD = ROOT / "model" / "weights" / "default" / "README.md"
DOC_FILES = sorted({README, MODEL_CARD, ROOT / "model" / "synth" / "README.md", *(ROOT / "docs").glob("*.md")})

LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
INLINE_CODE = re.compile(r"`[^`\n]*`")


def _prose(text: str) -> str:
    """The text outside code, where a bracket is a link and not an example."""
    return INLINE_CODE.sub("", FENCE.sub("", text))


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().lower().replace("`", "")
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = FENCE.sub("", path.read_text(encoding="utf-8"))
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} +(.+?) *#*$", text, re.M)}


def _links(path: Path) -> list[str]:
    return LINK.findall(_prose(path.read_text(encoding="utf-8")))


def test_slug_matches_github_anchors() -> None:
    assert _slug("The relationships pass (`relation_pass`)") == "the-relationships-pass-relation_pass"
    assert _slug("`GenerateOptions.max_repeats`") == "generateoptionsmax_repeats"
    assert _slug("Full-size checkpoints") == "full-size-checkpoints"


@pytest.mark.parametrize("doc", DOC_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc: Path) -> None:
    broken = []
    for target in _links(doc):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto: ...
            continue
        file_part, _, anchor = target.partition("#")
        dest = (doc.parent / file_part).resolve() if file_part else doc
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not broken, f"{doc.relative_to(ROOT)}: " + "; ".join(broken)


def test_every_doc_page_is_reachable_from_the_readme() -> None:
    linked = {(README.parent / t.partition("#")[0]).resolve() for t in _links(README) if not t.startswith("#")}
    missing = [p.name for p in (ROOT / "docs").glob("*.md") if p.resolve() not in linked]
    assert not missing, f"docs pages the README does not link: {missing}"
    assert MODEL_CARD.resolve() in linked


def test_readme_is_short_and_names_the_two_setup_commands() -> None:
    text = README.read_text(encoding="utf-8")
    assert len(text.encode()) <= 10 * 1024, f"README is {len(text.encode())} bytes"
    commands = {line.strip() for line in text.splitlines() if line.startswith("    ")}
    assert {"make serve", "make test"} <= commands
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^serve:", makefile, re.M) and re.search(r"^test:", makefile, re.M)


def _requirement_name(spec: str) -> str:
    return re.split(r"[<>=!~;\[ ]", spec, maxsplit=1)[0].strip().lower()


def test_readme_gives_the_licence_of_every_runtime_dependency() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    runtime = [*project["dependencies"]]
    for extra, specs in project.get("optional-dependencies", {}).items():
        if extra != "dev":
            runtime += specs
    section = README.read_text(encoding="utf-8").split("## Runtime dependencies and licences", 1)[1]
    unlisted = [
        name for name in map(_requirement_name, runtime)
        if not re.search(rf"(?<![\w-]){re.escape(name)}\s+\(", section, re.I)
    ]
    assert not unlisted, f"runtime dependencies without a licence in the README: {unlisted}"


def test_model_card_has_one_training_row_per_stage_with_an_existing_config() -> None:
    text = MODEL_CARD.read_text(encoding="utf-8")
    rows = re.findall(r"^\| *(\d+) *\| *(`[^`|]+`|—) *\|", text, re.M)
    stages = [int(n) for n, _ in rows]
    assert stages == list(range(stages[0], stages[0] + len(stages))) and len(stages) >= 17
    configs = ROOT / "model" / "training" / "configs"
    missing = [c for _, c in rows if c != "—" and not (configs / c.strip("`")).is_file()]
    assert not missing, f"model card names configs that do not exist: {missing}"
