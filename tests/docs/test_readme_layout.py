"""README's "Layout" tree names every module under mavsurv/, and nothing that is not there."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENTRY = re.compile(r"^(?P<indent>(?:  )*)(?P<name>[A-Za-z0-9_.]+/?)(?:\s{2,}.*)?$")


def layout_paths(readme: str) -> set[str]:
    """Paths named by the tree in README's "## Layout" section.

    Indentation is two spaces a level; ``name/`` is a folder, and a Python package's folder
    stands for its ``__init__.py``.
    """
    section = readme.split("\n## Layout", 1)[1].split("\n## ", 1)[0]
    tree = section.split("```text\n", 1)[1].split("```", 1)[0]
    stack: list[str] = []
    paths: set[str] = set()
    for line in tree.splitlines():
        m = ENTRY.match(line)
        assert m, f"README layout line not understood: {line!r}"
        depth = len(m.group("indent")) // 2
        assert depth <= len(stack), f"README layout: {line!r} is indented too far"
        del stack[depth:]
        name = m.group("name")
        if name.endswith("/"):
            stack.append(name[:-1])
            path = "/".join(stack)
            if path.startswith("mavsurv"):
                paths.add(path + "/__init__.py")
        else:
            paths.add("/".join([*stack, name]))
    return {p for p in paths if p.startswith("mavsurv/")}


def package_files() -> set[str]:
    """Files of the package: git's list when this is a checkout, else the tree on disk."""
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "mavsurv"],
                             cwd=ROOT, capture_output=True, text=True, check=True, timeout=60).stdout
        files = {ln for ln in out.splitlines() if ln}
    except (OSError, subprocess.CalledProcessError):
        files = set()
    if not files:
        files = {str(p.relative_to(ROOT)) for p in (ROOT / "mavsurv").rglob("*")
                 if p.is_file() and "__pycache__" not in p.parts}
    return {f for f in files if (ROOT / f).exists()}


def test_readme_layout_matches_the_package() -> None:
    named = layout_paths((ROOT / "README.md").read_text(encoding="utf-8"))
    actual = package_files()
    missing = sorted(actual - named)
    stale = sorted(named - actual)
    assert not missing, f"modules missing from README's Layout section: {missing}"
    assert not stale, f"README's Layout section names files that do not exist: {stale}"


def test_the_tree_is_read_by_indentation() -> None:
    tree = "\n## Layout\n\n```text\nmavsurv/   pkg\n  a.py     x\n  sub/     y\n    b.py   z\n```\n"
    assert layout_paths(tree) == {"mavsurv/__init__.py", "mavsurv/a.py", "mavsurv/sub/__init__.py",
                                  "mavsurv/sub/b.py"}
    # a module listed one level too shallow is a different path, so both checks above catch it
    shallow = tree.replace("    b.py", "  b.py")
    assert "mavsurv/b.py" in layout_paths(shallow) and "mavsurv/sub/b.py" not in layout_paths(shallow)


def test_readme_starts_with_the_two_set_up_commands() -> None:
    head = (ROOT / "README.md").read_text(encoding="utf-8").split("```sh\n", 1)[1].split("```", 1)[0]
    lines = head.strip().splitlines()
    assert len(lines) == 2
    # a fresh machine's two commands: both make and use a venv (PEP 668 refuses the system Python)
    venv = "python3 -m venv .venv && . .venv/bin/activate && "
    assert lines[0].startswith(venv + "python -m pip install -e . && mavsurv plan --grid missions/")
    assert lines[1] == venv + 'python -m pip install -q -e ".[test]" && python -m pytest -n 2 -q'
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").strip().splitlines()
    assert ci[-1] == lines[1]  # CI runs exactly the README's test line, and it is CI's last command
