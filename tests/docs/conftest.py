"""Run the shell examples of README.md and docs/*.md through Sybil.

Convention for a fenced ```console block (the README's "Documentation" section says the same):

* A line starting with ``$ `` is a command; the lines after it, up to the next ``$ `` line or
  the end of the block, are its expected output.  A command may continue on the next line
  after a trailing backslash.
* Each command runs in its own ``bash -c`` in a temporary workspace that looks like the
  repository root (``missions/`` copied, the rest of the top level linked, an empty ``out/``
  of its own; one workspace per document, so its blocks see each other's files), with
  ``mavsurv`` meaning ``sys.executable -m mavsurv`` and ``python``/``python3`` meaning
  ``sys.executable``, and the repository root first on PYTHONPATH, so the code under test is
  the checkout's own.  So the examples never write into the user's ``out/``
  (``tests/docs/test_doc_workspace.py`` checks it).
* The output compared is what a terminal shows: **stdout and stderr merged** in the order the
  program wrote them (PYTHONUNBUFFERED=1).  The CLI's progress bars are drawn only on a
  terminal; on a pipe click prints just the bar's label (``learning (improved)``,
  ``uploading``), so a block shows that label where the command has a bar.
* ``...`` on a line of its own matches any number of lines (also none); ``...`` inside a
  line matches any text on that line (in a run of dots the last three are the wildcard,
  so ``183.... s`` is ``183.`` followed by any text and `` s``).  Use it for what depends
  on machine speed or timing (wall times, steps/s) and say so in the prose.  Trailing spaces and trailing blank lines
  are ignored; everything else must match exactly.
* A command that exits non-zero must show ``[exit N]`` as its last output line; a
  command that exits 0 must not.
* A command ending in `` &`` runs in the background until the block ends (then it is
  terminated); its output is not compared, and no output lines may follow it.
* A loopback port a background command of the block listens on or sends to
  (``127.0.0.1:PORT``, e.g. an emulator) is replaced, everywhere in that block (commands
  and shown output), by a free ephemeral port picked when the block runs, so parallel
  test runs never share a port; the block reads as a user would type it.
* Commands that write files write under ``out/`` (the workspace's) or a temporary directory.

Blocks that show no output are written as ```sh and are not run.  A wrong shown output
fails: ``tests/docs/test_console_parser.py`` runs this parser on small bad snippets.
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import pytest
from sybil import Example, Sybil
from sybil.parsers.markdown import CodeBlockParser

ROOT = Path(__file__).resolve().parents[2]
DOC_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMAND_TIMEOUT_S = 300.0

#: Shell prelude: the names a reader types, bound to this interpreter and checkout.
_PRELUDE = (
    'mavsurv() { "$DOCS_PYTHON" -m mavsurv "$@"; }\n'
    'python3() { "$DOCS_PYTHON" "$@"; }\n'
    'python() { "$DOCS_PYTHON" "$@"; }\n'
)


@dataclass
class Command:
    """One ``$ `` line of a console block and the output shown after it."""

    line: int
    text: str
    expected: list[str] = field(default_factory=list)

    @property
    def background(self) -> bool:
        return self.text.rstrip().endswith("&") and not self.text.rstrip().endswith("&&")


def parse_console(source: str, first_line: int) -> list[Command]:
    """Split a console block into commands and their expected output."""
    commands: list[Command] = []
    lines = source.splitlines()
    i = 0
    while i < len(lines):
        raw = lines[i]
        if raw.startswith("$ "):
            text = raw[2:]
            start = i
            while text.endswith("\\") and i + 1 < len(lines):
                i += 1
                text = text[:-1] + "\n" + lines[i]
            commands.append(Command(line=first_line + start, text=text))
        elif commands:
            commands[-1].expected.append(raw)
        elif raw.strip():
            raise ValueError(f"line {first_line + i}: output before the first '$ ' command: {raw!r}")
        i += 1
    return commands


def _trim(lines: list[str]) -> list[str]:
    out = [ln.rstrip() for ln in lines]
    while out and not out[-1]:
        out.pop()
    return out


def expected_pattern(expected: list[str]) -> re.Pattern[str]:
    """A regex for the shown output: ``...`` lines match any lines, ``...`` in a line any text."""
    parts: list[str] = []
    for line in _trim(expected):
        if line.strip() == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            # In a run of dots the last three are the wildcard: "183.... s" is "183." + any + " s".
            parts.append(".*?".join(re.escape(p) for p in re.split(r"\.\.\.(?!\.)", line)) + r"\n")
    return re.compile("".join(parts))


def output_matches(expected: list[str], actual: str) -> bool:
    """True when ``actual`` (merged stdout+stderr) matches the shown lines."""
    text = "".join(ln + "\n" for ln in _trim(actual.splitlines()))
    return expected_pattern(expected).fullmatch(text) is not None


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["DOCS_PYTHON"] = sys.executable
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["PYTHONUNBUFFERED"] = "1"
    env["NO_COLOR"] = "1"
    env.pop("FORCE_COLOR", None)
    return env


#: Top-level entries of the repository a workspace does not link: its own out/ and no git.
_NOT_LINKED = ("out", ".git")


def make_workspace() -> Path:
    """A temporary directory that looks like the repository root to the examples, removed at exit.

    ``missions/`` is copied (the examples read it, and a slip that writes there stays in the
    copy); every other top-level entry but ``out`` and ``.git`` is a symbolic link to the
    repository's; ``out/`` is empty and the workspace's own.
    """
    ws = Path(tempfile.mkdtemp(prefix="mavsurv-docs-"))
    atexit.register(shutil.rmtree, ws, True)
    for entry in ROOT.iterdir():
        if entry.name in _NOT_LINKED:
            continue
        if entry.name == "missions":
            shutil.copytree(entry, ws / entry.name, symlinks=True)
        else:
            (ws / entry.name).symlink_to(entry, target_is_directory=entry.is_dir())
    (ws / "out").mkdir()
    return ws


_WORKSPACES: dict[str, Path] = {}


def workspace_for(key: str) -> Path:
    """The workspace of one document (made on first use), so its blocks run in order in one place."""
    if key not in _WORKSPACES:
        _WORKSPACES[key] = make_workspace()
    return _WORKSPACES[key]


def run_console_block(source: str, first_line: int, cwd: Path | None = None) -> str | None:
    """Run every command of a console block (in ``cwd``, default a shared workspace); None if all
    outputs match, else a report."""
    cwd = cwd if cwd is not None else workspace_for("")
    env = _env()
    background: list[subprocess.Popen[bytes]] = []
    failures: list[str] = []
    try:
        for cmd in _with_free_ports(parse_console(source, first_line)):
            script = _PRELUDE + cmd.text
            if cmd.background:
                if _trim(cmd.expected):
                    failures.append(f"line {cmd.line}: a background command (&) shows output")
                # Own session, so the whole process group can be ended when the block ends.
                background.append(subprocess.Popen(
                    ["bash", "-c", script.rstrip()[:-1]], cwd=cwd, env=env,
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
                continue
            proc = subprocess.run(["bash", "-c", script], cwd=cwd, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, timeout=COMMAND_TIMEOUT_S, check=False)
            actual = proc.stdout.decode("utf-8", "replace")
            if proc.returncode != 0:
                actual = actual.rstrip("\n") + f"\n[exit {proc.returncode}]\n"
            if not output_matches(cmd.expected, actual):
                failures.append(
                    f"line {cmd.line}: $ {cmd.text}\n--- shown\n" + "\n".join(_trim(cmd.expected))
                    + "\n--- got\n" + "\n".join(_trim(actual.splitlines())))
    finally:
        for p in background:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    return "\n\n".join(failures) or None


_LOOPBACK_PORT = re.compile(r"127\.0\.0\.1:(\d{2,5})\b")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _with_free_ports(commands: list[Command]) -> list[Command]:
    """The block's commands with the loopback ports of its background commands made ephemeral."""
    ports = {m for c in commands if c.background for m in _LOOPBACK_PORT.findall(c.text)}
    if not ports:
        return commands
    fresh = {p: str(_free_port()) for p in sorted(ports)}

    def sub(text: str) -> str:
        return _LOOPBACK_PORT.sub(lambda m: "127.0.0.1:" + fresh.get(m[1], m[1]), text)

    return [replace(c, text=sub(c.text), expected=[sub(x) for x in c.expected]) for c in commands]


class ConsoleCodeBlockParser(CodeBlockParser):
    """Sybil parser for ```console blocks: runs each ``$ `` command and compares its output."""

    language = "console"

    def evaluate(self, example: Example) -> str | None:
        return run_console_block(example.parsed, example.line + 1, cwd=workspace_for(str(example.path)))


#: The Sybil that the doc tests use; ``parse(path)`` gives a document whose examples run in order.
DOCS_SYBIL = Sybil(parsers=[ConsoleCodeBlockParser()], patterns=["*.md"])


@pytest.fixture(scope="session")
def warm_kernels(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The learner kernels compiled before any example runs, and checked to be.

    The examples show what a user sees on a warm numba cache; on a cold one (a fresh
    clone) ``plan`` first says "compiling the learner kernel ..." (``mavsurv/cli/first_run.py``).
    ``plan`` runs the chunked (resumable) kernels and ``reproduce`` the one-call ones: two
    specialisations per method, so both are compiled here, the first by ``plan`` itself.
    """
    from click.testing import CliRunner

    from mavsurv.cli import main
    from mavsurv.planning.learners import learn
    from mavsurv.planning.learners.jit_cache import pending_compiles
    from mavsurv.planning.mdp import PatrolMDP
    from mavsurv.planning.planner import METHODS, default_params
    from mavsurv.survey.survey_map import SurveyMap

    grid = ROOT / "missions" / "paper-6x6.yaml"
    smap = SurveyMap.from_yaml(grid)
    mdp = PatrolMDP.from_map(smap)
    methods = [m for m in METHODS if m != "exact"]
    out = tmp_path_factory.mktemp("warm-kernels")
    for m in methods:
        res = CliRunner().invoke(main, ["plan", "--grid", str(grid), "--method", m, "--max-iterations", "1000",
                                        "--allow-partial", "-q", "--out", str(out / m)])
        assert res.exit_code == 0, res.output
        learn(mdp, default_params(m, max_steps=1000), 0)
    n_states = smap.grid.n_cells * (1 << smap.n_targets) * smap.horizon
    params = [default_params(m) for m in methods]
    assert pending_compiles(params, n_states, resumable=True) == 0
    assert pending_compiles(params, n_states, resumable=False) == 0


@pytest.fixture(scope="session")
def docs_sybil(warm_kernels: None) -> Sybil:
    """The Sybil instance with the console parser (kernels warm)."""
    return DOCS_SYBIL


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """One test per Markdown file, so that its blocks run in order on one worker."""
    if "doc_path" in metafunc.fixturenames:
        metafunc.parametrize("doc_path", DOC_FILES, ids=[str(p.relative_to(ROOT)) for p in DOC_FILES])


@pytest.fixture(scope="session")
def run_block():  # type: ignore[no-untyped-def]
    """``run_console_block(source, first_line)``: None when the block holds, else a report."""
    return run_console_block
