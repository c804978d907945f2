"""``fly`` shows the current mission item and the sim time while it flies (issue 17, item 8):
a live line on a terminal, plain lines on a pipe with --progress, nothing with -q (or on a pipe
without --progress, so logs and the docs' examples are unchanged)."""

from __future__ import annotations

import os
import re
import select
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main

ROOT = Path(__file__).resolve().parents[2]
MAP = str(ROOT / "missions" / "paper-6x6.yaml")
FLY = ["fly", "--grid", MAP, "--method", "exact", "--speedup", "100"]
LINE = re.compile(r"^mavsurv: flying item (\d+) of 23 \((NAV_\w+|DO_\w+)\), sim (\d+\.\d) s$")

pytestmark = pytest.mark.timeout(300)


def _invoke(*args: str):
    res = CliRunner().invoke(main, list(args))
    assert res.exit_code == 0, res.output
    assert res.stdout.startswith("flight time "), res.stdout
    return res


def test_progress_on_a_pipe_names_item_and_sim_time():
    res = _invoke(*FLY, "--progress")
    rows = [LINE.match(line) for line in res.stderr.splitlines() if line.startswith("mavsurv: flying")]
    assert rows and all(rows), res.stderr
    seqs = [int(m.group(1)) for m in rows]
    sims = [float(m.group(3)) for m in rows]
    assert sims == sorted(sims) and all(0 <= s <= 23 for s in seqs)
    assert len(set(seqs)) == len(seqs)  # on a pipe: one line per item change, no repeats
    assert res.stderr.index("armed and started") < res.stderr.index("mavsurv: flying")


def test_no_progress_when_quiet_or_on_a_pipe_without_the_option():
    assert "flying" not in _invoke(*FLY, "--progress", "-q").stderr
    assert "flying" not in _invoke(*FLY).stderr


def test_a_terminal_gets_one_live_line_that_is_erased_at_the_end():
    master, slave = os.openpty()
    try:
        proc = subprocess.Popen([sys.executable, "-m", "mavsurv", *FLY], stdout=subprocess.PIPE, stderr=slave,
                                text=False)
        os.close(slave)
        err = b""
        while True:
            ready, _, _ = select.select([master], [], [], 120)
            if not ready:
                break
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            err += chunk
        out, _ = proc.communicate(timeout=120)
    finally:
        os.close(master)
    assert proc.returncode == 0, err
    assert out.startswith(b"flight time ")
    text = err.decode()
    assert "\rmavsurv: flying item " in text, text
    drawn = [part for part in text.split("\r") if part.startswith("mavsurv: flying")]
    assert drawn and all(LINE.match(part.rstrip()) for part in drawn), drawn
    assert text.rstrip(" ").endswith("\r"), repr(text[-80:])  # erased: the shell prompt starts clean
