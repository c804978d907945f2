"""The bad-input corpus (tests/data/bad/): each file gives exit 2 and exactly its one-line error.

``expected.tsv`` lists, per file, the command it is given to and the exact line
on stderr, as printed when run from the repository root.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
BAD = ROOT / "tests" / "data" / "bad"


def _cases() -> list[tuple[str, str, str]]:
    rows = []
    for line in (BAD / "expected.tsv").read_text(encoding="utf-8").splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, command, error = line.split("\t")
        rows.append((name, command, error))
    return rows


CASES = _cases()


def _args(name: str, command: str) -> list[str]:
    words = command.split()
    path = f"tests/data/bad/{name}"
    # "plan --grid FILE"; "show FILE [--autopilot px4]"
    return [*words, path, "-q"] if words[0] == "plan" else [words[0], path, *words[1:]]


def test_the_corpus_is_complete():
    files = {p.name for p in BAD.iterdir() if p.name != "expected.tsv"}
    assert files == {name for name, _, _ in CASES}
    assert len(files) >= 40
    suffixes = {Path(n).suffix for n in files}
    assert {".yaml", ".plan", ".waypoints", ".json", ".geojson"} <= suffixes


@pytest.mark.parametrize(("name", "command", "error"), CASES, ids=[c[0] for c in CASES])
def test_bad_file_gives_exactly_its_line(name, command, error, monkeypatch):
    monkeypatch.chdir(ROOT)
    res = CliRunner().invoke(main, _args(name, command))
    assert isinstance(res.exception, SystemExit), res.exception  # not a traceback
    assert res.exit_code == 2
    assert res.stdout == ""
    assert res.stderr == error + "\n"


@pytest.mark.parametrize("name", ["python-tag.yaml", "truncated.plan", "short-row.waypoints"])
def test_bad_file_in_a_real_process(name):
    command = next(c for n, c, _ in CASES if n == name)
    error = next(e for n, _, e in CASES if n == name)
    proc = subprocess.run([sys.executable, "-m", "mavsurv", *_args(name, command)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert (proc.returncode, proc.stdout, proc.stderr) == (2, "", error + "\n")
