"""The doc examples run in a workspace of their own: the user's out/ is never written or deleted.

README.md's first line writes ``out/paper-6x6``; docs/reproduction.md's example writes the
same folder and docs/sweeps.md's starts with ``rm -rf out/sweep-doc``.  Run from the
repository root they would overwrite or delete what the user made.
"""

from __future__ import annotations

import os
from pathlib import Path

from .conftest import DOC_FILES, ROOT, make_workspace, run_console_block, workspace_for


def out_snapshot(path: Path) -> object:
    """Every path under ``path`` with its size and modification time (None: absent), as tests/conftest.py notes."""
    if not path.exists():
        return None
    return sorted((str(p.relative_to(path)), st.st_size, st.st_mtime_ns) for p in path.rglob("*") for st in [p.lstat()])


def test_a_block_that_writes_out_leaves_the_repositorys_out_alone() -> None:
    # the two folders the docs write and delete (the whole out/ is guarded by tests/conftest.py
    # at the end of a run; here only these, so a user's other work in out/ cannot interfere)
    touched = [ROOT / "out" / "paper-6x6", ROOT / "out" / "sweep-doc"]
    before = [out_snapshot(p) for p in touched]
    ws = make_workspace()
    block = ("$ rm -rf out/sweep-doc\n"
             "$ mavsurv plan --grid missions/paper-6x6.yaml --method exact --out out/paper-6x6 -q\n"
             "...\n"
             "wrote out/paper-6x6/route.json\n"
             "...\n"
             "$ ls out\n"
             "paper-6x6\n")
    assert run_console_block(block, 1, cwd=ws) is None
    assert (ws / "out" / "paper-6x6" / "route.json").is_file()
    assert [out_snapshot(p) for p in touched] == before


def test_the_workspace_sees_the_repository_but_owns_out_and_missions() -> None:
    ws = make_workspace()
    assert (ws / "out").is_dir() and not (ws / "out").is_symlink() and not any((ws / "out").iterdir())
    assert not (ws / "missions").is_symlink()
    assert (ws / "missions" / "paper-6x6.yaml").read_bytes() == (ROOT / "missions" / "paper-6x6.yaml").read_bytes()
    assert os.path.realpath(ws / "docs") == str(ROOT / "docs")
    assert Path(os.path.realpath(ws)) != ROOT


def test_each_document_runs_in_its_own_workspace() -> None:
    spaces = {workspace_for(str(p)) for p in DOC_FILES[:2]}
    assert len(spaces) == 2 and ROOT not in spaces
