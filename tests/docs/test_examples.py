"""Every ```console example in README.md and docs/*.md runs as written (see conftest.py)."""

from __future__ import annotations

import re
from pathlib import Path

from sybil import Sybil
from sybil.example import SybilFailure

FENCE = re.compile(r"^(`{3,})(\S*)\s*$")


def test_console_examples_run_as_written(doc_path: Path, docs_sybil: Sybil) -> None:
    failures = []
    for example in docs_sybil.parse(doc_path).examples():
        try:
            example.evaluate()
        except SybilFailure as exc:
            failures.append(str(exc))
    assert not failures, "\n\n".join(failures)


def _blocks(path: Path) -> list[tuple[int, str, list[str]]]:
    """(line, language, lines) of every top-level fenced block."""
    blocks, current = [], None
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        m = FENCE.match(line)
        if current is None and m:
            current = (n, m.group(2), [])
        elif current is not None and line.startswith("```") and not line.strip("`").strip():
            blocks.append(current)
            current = None
        elif current is not None:
            current[2].append(line)
    assert current is None, f"{path}: unclosed fence at line {current[0]}"
    return blocks


def test_every_block_says_what_it_is(doc_path: Path) -> None:
    """No unlabelled fences, and no prompt lines hiding in blocks that are not run."""
    for line, lang, lines in _blocks(doc_path):
        assert lang, f"{doc_path.name}:{line}: fenced block without a language (console, sh, text, ...)"
        if lang != "console":
            prompts = [ln for ln in lines if ln.startswith("$ ")]
            assert not prompts, f"{doc_path.name}:{line}: ```{lang} block has '$ ' commands; make it ```console"
