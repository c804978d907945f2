"""The linters CI relies on, run from the test suite so that a regression fails it.

ruff (rule set in ``pyproject.toml``), ``mypy --strict`` over the whole package and
import-linter's layer contracts each run in a subprocess on the real tree.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run(*cmd: str, timeout_s: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(list(cmd), cwd=ROOT, capture_output=True, text=True, timeout=timeout_s, check=False)


def test_ruff_is_clean() -> None:
    proc = _run(sys.executable, "-m", "ruff", "check", "mavsurv", "tests", "benchmarks", "--output-format", "concise")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]


def test_mypy_strict_is_clean() -> None:
    proc = _run(sys.executable, "-m", "mypy", "--strict", "mavsurv")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]


def test_import_layers_are_kept() -> None:
    exe = shutil.which("lint-imports")
    if exe is None:
        pytest.fail("lint-imports (import-linter) is not installed; it is in the [test] extra")
    proc = _run(exe, "--no-cache")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "broken" not in proc.stdout.split("Contracts:")[-1].replace("0 broken", "")


def test_modules_stay_small() -> None:
    """One concept per module: none grows past ~400 lines."""
    too_long = {
        str(p.relative_to(ROOT)): n
        for p in (ROOT / "mavsurv").rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > 420
    }
    assert not too_long, too_long
