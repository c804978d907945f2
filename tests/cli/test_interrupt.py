"""Interrupting commands with real signals: exit 130 (143 for SIGTERM), one line, no half-written file.

Each command runs as ``python -m mavsurv`` in a subprocess and gets a real SIGINT
once it is provably in the middle of its work: learning (``plan``), running trials
(``reproduce``), blocked reading its input from a FIFO (``export``, ``show``),
downloading from a slow emulated vehicle (``download``), flying (``fly``).
``emulate`` (exit 0, "stopped" line, a final ``stop`` event in ``--log``) is
covered in tests/emulator/test_cli_emulate.py.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mavsurv.mission import formats

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"

#: A map whose learning takes seconds (2.3 M states), so a signal lands mid-learning.
BIG_MAP = """\
name: big
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
cell_size_m: 10
rows: 14
cols: 14
altitude_m: 30
start: [0, 0]
end: [13, 13]
horizon: 40
targets:
  - {name: A, cell: [2, 11]}
  - {name: B, cell: [11, 2]}
  - {name: C, cell: [6, 6]}
  - {name: D, cell: [9, 12]}
  - {name: E, cell: [12, 8]}
  - {name: F, cell: [3, 4]}
  - {name: G, cell: [7, 1]}
"""


class Child:
    """``python -m mavsurv ARGS`` with stderr read line by line on a thread."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "mavsurv", *map(str, args)], cwd=cwd, text=True,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.rusage: resource.struct_rusage | None = None

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self.lines.append("<eof>")
            self._cond.notify_all()

    def wait_for(self, needle: str, timeout_s: float = 120.0) -> None:
        """Wait until a stderr line contains ``needle`` (fails on exit or after the deadline)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not any(needle in ln for ln in self.lines):
                assert "<eof>" not in self.lines, f"exited before {needle!r}: {self.lines}"
                left = deadline - time.monotonic()
                assert left > 0, f"no {needle!r} within {timeout_s} s: {self.lines}"
                self._cond.wait(left)

    def finish(self, timeout_s: float = 60.0) -> tuple[int, list[str]]:
        """Wait for the exit; returns (exit code, stderr lines) and keeps the child's CPU usage."""
        deadline = time.monotonic() + timeout_s
        while True:
            pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                self.proc.kill()
                pytest.fail(f"still running {timeout_s} s after the signal: {self.lines}")
            time.sleep(0.02)
        self.rusage = usage
        self.proc.returncode = os.waitstatus_to_exitcode(status)
        self._reader.join(10)
        return self.proc.returncode, [ln for ln in self.lines if ln != "<eof>"]

    def kill(self) -> None:
        if self.proc.returncode is None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def _assert_one_line(code: int, lines: list[str], want_code: int = 130, line: str = "mavsurv: interrupted") -> None:
    assert code == want_code, lines
    assert not any("Traceback" in ln for ln in lines), lines
    assert lines and lines[-1] == line, lines
    assert sum("mavsurv:" in ln for ln in lines) == 1, lines


def _assert_no_partial_files(folder: Path) -> None:
    """Every file present is complete (parses), and no temporary file is left."""
    if not folder.exists():
        return
    for p in folder.iterdir():
        if p.is_fifo():
            continue
        assert not p.name.endswith(".tmp"), f"temporary file left behind: {p}"
        if p.suffix in (".json", ".geojson"):
            json.loads(p.read_text(encoding="utf-8"))
        elif p.suffix in (".plan", ".waypoints"):
            formats.read(p)
        elif p.suffix == ".png":
            assert p.read_bytes().endswith(b"IEND\xaeB`\x82"), p


@pytest.fixture
def child():
    started: list[Child] = []

    def start(args: list[str], cwd: Path) -> Child:
        c = Child(args, cwd)
        started.append(c)
        return c

    yield start
    for c in started:
        c.kill()


def test_reproduce_stops_at_once_and_writes_no_table(child, tmp_path):
    # 2,000 trials of the paper's learner take ~70 s of CPU (34 ms each, measured):
    # an interrupted run must stop after a small fraction of that.
    out = tmp_path / "table"
    c = child(["reproduce", "--grid", MISSIONS / "paper-6x6.yaml", "--trials", "2000", "--out", out], tmp_path)
    c.wait_for("reproducing")
    time.sleep(1.0)  # well into the trials
    c.proc.send_signal(signal.SIGINT)
    code, lines = c.finish()
    _assert_one_line(code, lines)
    assert not out.exists()
    assert c.rusage is not None
    cpu_s = c.rusage.ru_utime + c.rusage.ru_stime
    assert cpu_s < 30.0, f"{cpu_s:.1f} s of CPU: the queued trials were run after Ctrl-C"


def test_a_second_ctrl_c_prints_no_traceback(child, tmp_path):
    c = child(["reproduce", "--grid", MISSIONS / "paper-6x6.yaml", "--trials", "2000"], tmp_path)
    c.wait_for("reproducing")
    for _ in range(3):  # until reaped, the child (or its zombie) can be signalled
        os.kill(c.proc.pid, signal.SIGINT)
        time.sleep(0.02)
    code, lines = c.finish()
    _assert_one_line(code, lines)


@pytest.mark.parametrize(("sig", "code", "line"), [(signal.SIGINT, 130, "mavsurv: interrupted"),
                                                   (signal.SIGTERM, 143, "mavsurv: terminated")])
def test_plan_interrupted_while_learning_leaves_no_file(child, tmp_path, sig, code, line):
    grid = tmp_path / "big.yaml"
    grid.write_text(BIG_MAP, encoding="utf-8")
    out = tmp_path / "out"
    c = child(["plan", "--grid", grid, "--out", out], tmp_path)
    c.wait_for("learning")
    c.proc.send_signal(sig)
    got, lines = c.finish(timeout_s=120)
    _assert_one_line(got, [ln for ln in lines if not ln.startswith("learning")], code, line)
    _assert_no_partial_files(out)


def _fifo_child(child, tmp_path: Path, args_for, src: Path) -> tuple[Child, Path]:
    fifo = tmp_path / f"in{src.suffix}"
    os.mkfifo(fifo)
    c = child(args_for(fifo), tmp_path)
    # open() of a FIFO returns once the reader has opened it too: the command is then in
    # the middle of reading its input, and stays blocked until we write the rest.
    with open(fifo, "w", encoding="utf-8") as w:
        text = src.read_text(encoding="utf-8")
        w.write(text[: len(text) // 2])
        w.flush()
        time.sleep(0.3)
        c.proc.send_signal(signal.SIGINT)
        c.finish()
    return c, fifo


@pytest.mark.parametrize("command", ["export", "show"])
def test_export_and_show_interrupted_while_reading(child, tmp_path, command):
    src = MISSIONS / "paper-6x6" / "paper-6x6.plan"
    target = tmp_path / ("out.waypoints" if command == "export" else "out.png")

    def args_for(fifo: Path) -> list[str]:
        if command == "export":
            return ["export", fifo, "--format", "wpl", "-o", target]
        return ["show", fifo, "--png", target]

    c, _ = _fifo_child(child, tmp_path, args_for, src)
    code, lines = c.proc.returncode, [ln for ln in c.lines if ln != "<eof>"]
    _assert_one_line(code, lines)
    assert not target.exists()
    _assert_no_partial_files(tmp_path)


def test_download_interrupted_mid_transfer_writes_no_file(child, tmp_path):
    from mavsurv.emulator import Emulator
    from mavsurv.link.address import from_options
    from mavsurv.link.vehicle_link import VehicleLink

    out = tmp_path / "back.plan"
    mission = formats.read(MISSIONS / "paper-6x6" / "paper-6x6.plan")
    # 0.15 s each way per datagram: the download of the mission takes several seconds.
    with Emulator(autopilot="px4", delay_s=0.15) as emu:
        with VehicleLink.connect(from_options(emu.address, None, None), timeout_s=30) as link:
            link.upload(mission, verify=False)
        c = child(["download", "--udp", emu.address, "-o", out], tmp_path)
        c.wait_for("downloading")
        time.sleep(0.5)
        c.proc.send_signal(signal.SIGINT)
        code, lines = c.finish()
    _assert_one_line(code, [ln for ln in lines if ln.strip() != "downloading"])
    assert not out.exists()
    _assert_no_partial_files(tmp_path)


def test_fly_interrupted_in_flight_writes_no_track(child, tmp_path):
    out = tmp_path / "flight"
    c = child(["fly", "--grid", MISSIONS / "paper-6x6.yaml", "--speedup", "1", "--out", out], tmp_path)
    c.wait_for("mavsurv: ")  # the first status line (upload, arming, flight)
    c.proc.send_signal(signal.SIGINT)
    code, lines = c.finish()
    assert code == 130, lines
    assert not any("Traceback" in ln for ln in lines), lines
    assert lines[-1] == "mavsurv: interrupted", lines
    assert not out.exists()
