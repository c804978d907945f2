"""Every third-party import is a declared dependency: deptry on the real tree, in a subprocess.

deptry (configured in pyproject.toml ``[tool.deptry]``) reads the imports and the
declarations, so a module imported but not declared (as ``ortools`` once was) fails the
suite here and not on a user's fresh venv.  Three runs:

* the package: every import is a main dependency or one of an extra, never a test tool;
* the package without :mod:`mavsurv.sweep`: only main dependencies, so ``plan``, ``fly``
  and ``upload`` work on ``pip install mavsurv`` (the ``cluster`` extra is for sweeps);
* the development code (tests/, benchmarks/): every import is declared, the test extra included.

And an extra that is missing gives one line naming it, exit 2, no traceback.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _deptry(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "deptry", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, check=False)


def _ok(proc: subprocess.CompletedProcess[str]) -> None:
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    assert "Success! No dependency issues found." in proc.stdout + proc.stderr


def test_the_package_imports_only_declared_dependencies() -> None:
    _ok(_deptry("."))


def test_outside_sweeps_the_package_needs_no_extra() -> None:
    excluded = ["\\.venv", "venv", "build", "dist", "\\.git", "mavsurv\\.egg-info", "tests", "benchmarks",
                "mavsurv/sweep/"]
    args = [a for e in excluded for a in ("--exclude", e)]
    # the cluster extra counted as development-only: an import of it outside mavsurv/sweep is DEP004
    _ok(_deptry(".", *args, "--optional-dependencies-dev-groups", "test,cluster"))


def test_tests_and_benchmarks_import_only_declared_dependencies() -> None:
    # DEP004 (a test-extra module imported) is what development code does; DEP002 is judged above
    _ok(_deptry("tests", "benchmarks", "--exclude", "\\.venv", "--ignore", "DEP002,DEP004"))


def test_deptry_finds_an_undeclared_import(tmp_path: Path) -> None:
    """The check can fail: a project importing a module it does not declare is reported."""
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "demo"\nversion = "0"\ndependencies = ["numpy"]\n')
    (tmp_path / "demo").mkdir()
    (tmp_path / "demo" / "__init__.py").write_text("import numpy\nimport ortools\n")
    proc = subprocess.run([sys.executable, "-m", "deptry", "."], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300, check=False)
    assert proc.returncode == 1
    assert "'ortools' imported but" in proc.stdout + proc.stderr


@pytest.mark.parametrize(("argv", "missing"), [
    (["sweep", "missions/paper-6x6.yaml", "--seeds", "1"], "pandas"),
    (["tune", "missions/paper-6x6.yaml", "--scheduler", "tcp://127.0.0.1:9"], "distributed"),
])
def test_a_missing_extra_is_one_line_naming_it(argv: list[str], missing: str) -> None:
    # the module is made unimportable in the child only (None in sys.modules: ImportError on import)
    code = (f"import sys; sys.modules[{missing!r}] = None; sys.argv = ['mavsurv', *{argv!r}]; "
            "from mavsurv.cli import run; run()")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          check=False)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"mavsurv: error: mavsurv {argv[0]}")
    assert f"{missing} not installed" in lines[0]
    assert lines[0].endswith("needs the 'cluster' extra: pip install 'mavsurv[cluster]'")
