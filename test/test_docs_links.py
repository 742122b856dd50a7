"""The docs' links and the committed files they name exist: a relative Markdown link resolves to a file (and its
``#anchor`` to a heading of it, as GitHub makes anchors), an image to a committed picture, and a ``runs/…`` path in
backticks to a file or folder of the repository (paths with a placeholder such as ``<name>`` are not paths)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ["README.md", "bags/README.md", "CONTRIBUTING.md", *sorted(str(p.relative_to(ROOT)) for p in
                                                               (ROOT / "docs").glob("*.md"))]
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
_RUNS_PATH = re.compile(r"`(runs/[^`\s]+)`")


def _prose(text: str) -> str:
    """The text outside code fences (a fenced command may name an output that does not exist yet)."""
    return re.sub(r"^\s*```.*?^\s*```", "", text, flags=re.S | re.M)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]|<[^>]+>", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    return {slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.*?)\s*$", _prose(path.read_text()), re.M)}


@pytest.mark.parametrize("doc", DOCS)
def test_links_resolve(doc):
    path = ROOT / doc
    bad = []
    for target in _LINK.findall(_prose(path.read_text())):
        if re.match(r"[a-z]+:", target):  # http(s), mailto: not checked here
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        if not dest.exists():
            bad.append(f"{target}: {dest} does not exist")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target}: no heading with anchor #{anchor} in {dest.relative_to(ROOT)}")
    assert not bad, f"{doc}: " + "; ".join(bad)


@pytest.mark.parametrize("doc", DOCS)
def test_named_run_files_exist(doc):
    text = _prose((ROOT / doc).read_text())
    missing = [p for p in _RUNS_PATH.findall(text) if not re.search(r"[<>{}…*]", p) and not (ROOT / p).exists()]
    assert not missing, f"{doc} names files that are not in the repository: {missing}"


def test_slug_is_githubs():
    assert slug("Feature map, Q-learner, update rule") == "feature-map-q-learner-update-rule"
    assert slug("MaxEnt's Adam step") == "maxents-adam-step"
    assert slug("Where to change X") == "where-to-change-x"
