"""A past revision of this repository as a peer measured in the same run.

``tree(rev)`` extracts ``git archive rev`` into a temporary folder (once per
revision and process) and returns its root; put it first on ``PYTHONPATH`` to
import that revision's ``mavsurv`` instead of this checkout's.  Its numba cache
lives in its own ``__pycache__`` folders, so it never touches this checkout's.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_TREES: dict[str, Path] = {}


def tree(rev: str) -> Path:
    """The root of revision ``rev`` extracted into a temporary folder."""
    if rev not in _TREES:
        out = Path(tempfile.mkdtemp(prefix=f"mavsurv-{rev[:12]}-"))
        atexit.register(shutil.rmtree, out, True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(out)], input=archive, check=True)
        _TREES[rev] = out
    return _TREES[rev]


def env_for(root: Path, **extra: str) -> dict[str, str]:
    """The environment that imports ``mavsurv`` from ``root``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root), *filter(None, [env.get("PYTHONPATH")])])
    env.update(extra)
    return env


def short(rev: str) -> str:
    """``rev`` as an abbreviated commit hash."""
    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", rev], check=True,
                          capture_output=True, text=True).stdout.strip()
