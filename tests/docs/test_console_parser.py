"""The console-block parser fails on a wrong shown output and passes a right one."""

from __future__ import annotations

import os
import textwrap
import time
from pathlib import Path

import pytest
from sybil import Sybil
from sybil.example import SybilFailure


def _evaluate(tmp_path: Path, sybil: Sybil, markdown: str) -> list[str]:
    doc = tmp_path / "snippet.md"
    doc.write_text(textwrap.dedent(markdown), encoding="utf-8")
    failures = []
    examples = list(sybil.parse(doc).examples())
    assert examples, "the parser found no console block"
    for example in examples:
        try:
            example.evaluate()
        except SybilFailure as exc:
            failures.append(str(exc))
    return failures


GOOD = """\
    Text.

    ```console
    $ echo one; echo two >&2
    one
    two
    $ python3 -c "print('took 1.234 s'); print('a'); print('b'); print('end')"
    took ... s
    ...
    end
    $ echo 'flight 183.6 s'
    flight 183.... s
    $ mavsurv export --format nope route.json
    ...
    [exit 2]
    ```
"""


def test_right_output_passes(tmp_path: Path, docs_sybil: Sybil) -> None:
    assert _evaluate(tmp_path, docs_sybil, GOOD) == []


@pytest.mark.parametrize("block, why", [
    ("$ echo one\ntwo\n", "wrong line"),
    ("$ echo one; echo two\none\n", "a missing line"),
    ("$ echo one\none\ntwo\n", "an extra shown line"),
    ("$ echo 'took 1.5 s'\ntook ... ms\n", "a wildcard does not hide the rest of the line"),
    ("$ echo 'took 13.5 s'\ntook 12.... s\n", "digits before a wildcard are compared"),
    ("$ python3 -c 'import sys; sys.exit(3)'\n", "a non-zero exit not shown"),
    ("$ python3 -c 'import sys; sys.exit(3)'\n[exit 2]\n", "the wrong exit code"),
    ("$ true\n[exit 1]\n", "an exit shown for a command that succeeds"),
    ("$ echo warn >&2\n", "stderr is compared too"),
    ("$ mavsurv plan --grid missions/paper-6x6.yaml --method exact -q\n...\nreward 41.00 ...\n",
     "a wrong figure from the real CLI"),
])
def test_wrong_output_fails(tmp_path: Path, docs_sybil: Sybil, block: str, why: str) -> None:
    markdown = "Intro.\n\n```console\n" + block + "```\n"
    failures = _evaluate(tmp_path, docs_sybil, markdown)
    assert len(failures) == 1, why
    assert "did not evaluate as expected" in failures[0]


def test_failure_names_the_line_and_both_outputs(tmp_path: Path, docs_sybil: Sybil) -> None:
    markdown = "# t\n\nsome text\n\n```console\n$ echo 42\n41\n```\n"
    (failure,) = _evaluate(tmp_path, docs_sybil, markdown)
    assert "line 6: $ echo 42" in failure
    assert "--- shown\n41\n--- got\n42" in failure


def test_background_command_is_stopped_at_block_end(tmp_path: Path, docs_sybil: Sybil) -> None:
    pidfile = tmp_path / "pid"
    markdown = (f"```console\n$ sleep 60 & echo $! > {pidfile}; wait &\n"
                f"$ while [ ! -s {pidfile} ]; do sleep 0.05; done; echo after\nafter\n```\n")
    assert _evaluate(tmp_path, docs_sybil, markdown) == []
    pid = int(pidfile.read_text())
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:   # the killed sleep may linger as a zombie until reaped
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().split(") ")[1].startswith("Z"):
                    return
        except FileNotFoundError:
            return
        time.sleep(0.05)
    pytest.fail("the background command was not stopped")


def test_output_before_a_command_is_refused(tmp_path: Path, docs_sybil: Sybil) -> None:
    with pytest.raises(ValueError, match="output before the first"):
        _evaluate(tmp_path, docs_sybil, "```console\nstray\n$ echo x\nx\n```\n")
