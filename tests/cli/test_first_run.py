"""The first-run note: `plan` says on stderr that numba compiles, exactly when its cache is cold."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"
NOTE = "compiling the learner kernel (first run only, ~2 s)..."


def _plan(cache: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))  # an empty folder is a cold cache
    return subprocess.run([sys.executable, "-m", "mavsurv.cli", "plan", "--grid", str(PAPER), "-q", *args],
                          capture_output=True, text=True, timeout=600, env=env, cwd=ROOT)


def test_the_note_comes_once_on_a_cold_cache_and_never_again(tmp_path: Path) -> None:
    cold = _plan(tmp_path)
    assert cold.returncode == 0, cold.stderr
    assert cold.stderr.splitlines() == [NOTE]
    assert any(tmp_path.rglob("*.nbi"))  # numba wrote its cache there
    warm = _plan(tmp_path)
    assert warm.returncode == 0, warm.stderr
    assert warm.stderr == ""
    assert warm.stdout == cold.stdout  # same route either way


def test_each_method_structure_is_its_own_compile(tmp_path: Path) -> None:
    assert _plan(tmp_path).stderr.splitlines() == [NOTE]  # improved (the default)
    paper = _plan(tmp_path, "--method", "paper")
    assert paper.returncode == 0, paper.stderr
    assert paper.stderr.splitlines() == [NOTE]  # a different specialisation: compiled now, once
    assert _plan(tmp_path, "--method", "paper").stderr == ""


def test_exact_on_a_small_map_compiles_nothing(tmp_path: Path) -> None:
    exact = _plan(tmp_path, "--method", "exact")
    assert exact.returncode == 0, exact.stderr
    assert exact.stderr == ""
    assert not any(tmp_path.rglob("*.nbi"))  # the numpy sweep: no numba function ran


def test_plan_and_reproduce_compile_their_own_specialisations(tmp_path: Path) -> None:
    # plan runs the resumable kernel (chunks, for its progress bar); reproduce the one-call
    # kernels of batch trials: the note counts what each will compile, and is right both times
    assert _plan(tmp_path, "--method", "paper").stderr.splitlines() == [NOTE]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))

    def reproduce() -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "mavsurv.cli", "reproduce", "--grid", str(PAPER), "--trials", "1",
                               "-q"], capture_output=True, text=True, timeout=600, env=env, cwd=ROOT)

    cold = reproduce()
    assert cold.returncode == 0, cold.stderr
    # paper and scheduled one-call kernels and the RTDP learner's: none compiled by the plan above
    assert cold.stderr.splitlines() == ["compiling the learner kernels (first run only, ~6 s)..."]
    warm = reproduce()
    assert warm.returncode == 0 and warm.stderr == ""
    assert _plan(tmp_path, "--method", "paper").stderr == ""
