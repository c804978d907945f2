"""Names the docs point to exist: ``mavsurv.x.y`` objects, ``mavsurv/...``, ``tests/...``
and ``benchmarks/...`` paths (so a moved module cannot leave a stale pointer behind)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DOTTED = re.compile(r"(?<![\w/.])mavsurv(?:\.\w+)+")
PATH = re.compile(r"(?<![\w/.])(?:mavsurv|tests|benchmarks|missions|docs)/[\w./-]*")


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


@pytest.mark.parametrize("doc", DOCS, ids=[str(p.relative_to(ROOT)) for p in DOCS])
def test_dotted_names_resolve(doc: Path) -> None:
    names = sorted(set(DOTTED.findall(doc.read_text(encoding="utf-8"))))
    stale = [n for n in names if not _resolves(n)]
    assert not stale, f"{doc.name} names what does not exist: {stale}"


@pytest.mark.parametrize("doc", DOCS, ids=[str(p.relative_to(ROOT)) for p in DOCS])
def test_paths_exist(doc: Path) -> None:
    text = doc.read_text(encoding="utf-8")
    paths = {p.rstrip(".,:;)") for p in PATH.findall(text)}
    # paths the examples write (under out/) and the README's deliberate typo are not sources
    stale = sorted(p for p in paths if not p.startswith("out/") and p != "missions/paper-6x6.yml"
                   and not (ROOT / p).exists())
    assert not stale, f"{doc.name} points to paths that do not exist: {stale}"
