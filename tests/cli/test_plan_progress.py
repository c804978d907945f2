"""`plan`'s progress bar moves while the learner runs (issue 17, item 8).

The bar is drawn only on a terminal (on a pipe click prints just its label), so the CLI
runs here with its stderr on a pseudo-terminal, as a user sees it, and the percentages
it drew are read back from that terminal.
"""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"


def _plan_on_a_terminal(*args: str) -> tuple[str, str, int]:
    """Run ``mavsurv plan`` with stderr on a pseudo-terminal: (stdout, terminal text, exit code)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv.cli", "plan", "--grid", str(PAPER), *args],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave, cwd=ROOT)
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 600
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if not ready:
                if proc.poll() is not None:
                    break
                continue
            try:
                chunk = os.read(master, 4096)
            except OSError:  # EIO: the child closed its end
                break
            if not chunk:
                break
            seen += chunk
        assert proc.stdout is not None
        out = proc.stdout.read().decode()
        code = proc.wait(timeout=60)
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return out, seen.decode(errors="replace"), code


def _percentages(terminal: str, label: str) -> list[int]:
    return [int(p) for p in re.findall(rf"learning \({label}\)\s+\[[#-]+\]\s+(\d+)%", terminal)]


@pytest.mark.parametrize(("method", "between"), [("paper", 4), ("scheduled", 3)])
def test_the_bar_shows_steps_done_while_learning(method: str, between: int) -> None:
    out, terminal, code = _plan_on_a_terminal("--method", method)
    assert code == 0, terminal
    shown = _percentages(terminal, method)
    assert shown[0] == 0 and shown[-1] == 100  # starts empty, ends full
    assert shown == sorted(shown)
    assert len({p for p in shown if 0 < p < 100}) >= between, terminal  # it moved in between
    quiet = subprocess.run([sys.executable, "-m", "mavsurv.cli", "plan", "--grid", str(PAPER), "--method", method,
                            "-q"], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert quiet.returncode == 0, quiet.stderr
    assert out == quiet.stdout  # the bar changes nothing the plan prints


def test_scheduled_bar_counts_against_its_schedule() -> None:
    # 320,000 steps in chunks of 100,000: 0, 31, 62, 93 and 100 %
    _, terminal, code = _plan_on_a_terminal("--method", "scheduled")
    assert code == 0, terminal
    assert sorted(set(_percentages(terminal, "scheduled"))) == [0, 31, 62, 93, 100]
