"""MAVProxy (driven over stdin) against the emulator: wp load / wp list / a flight in AUTO."""

from __future__ import annotations

import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.timeout(120)

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))


class MavProxy:
    """A MAVProxy process whose console we write to and read from."""

    def __init__(self, address: str, cwd: Path) -> None:
        env = dict(os.environ, MAVLINK20="1")
        self.proc = subprocess.Popen(
            [
                sys.executable,
                MAVPROXY,
                f"--master=udpout:{address}",
                "--no-state",
                "--nowait",
                "--default-modules=wp,mode,arm,cmdlong,param",
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=cwd,
            env=env,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.log: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip())

    def send(self, cmd: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()

    def expect(self, text: str, timeout_s: float = 20.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.log.append(line)
            if text in line:
                return line
        raise AssertionError(f"MAVProxy never printed {text!r}; output:\n" + "\n".join(self.log[-40:]))

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)
        for pipe in (self.proc.stdin, self.proc.stdout):
            if pipe is not None:
                pipe.close()


def write_wpl(path: Path, items) -> None:
    rows = ["QGC WPL 110"]
    for it in items:
        p = [it.param1, it.param2, it.param3, 0.0 if it.param4 != it.param4 else it.param4]
        rows.append(
            "\t".join(
                str(v)
                for v in (
                    it.seq,
                    1 if it.seq == 0 else 0,
                    {5: 0, 6: 3}.get(it.frame, it.frame),
                    it.command,
                    *p,
                    it.x / 1e7,
                    it.y / 1e7,
                    it.z,
                    it.autocontinue,
                )
            )
        )
    path.write_text("\n".join(rows) + "\n")


def read_wpl(path: Path) -> list[list[float]]:
    return [[float(v) for v in line.split()] for line in path.read_text().splitlines()[1:] if line.strip()]


def test_mavproxy_wp_load_list_and_fly_in_auto(emulator, square, tmp_path):
    emu = emulator(autopilot="ardupilot", speedup=20)
    items = square("ardupilot", hold_s=2.0)
    src = tmp_path / "square.waypoints"
    write_wpl(src, items)
    mp = MavProxy(emu.address, tmp_path)
    try:
        mp.expect("online system 1")
        mp.send(f"wp load {src}")
        mp.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
        stored = emu.mission()
        assert [it.command for it in stored] == [it.command for it in items]
        assert all(abs(a.x - b.x) <= 1 and abs(a.y - b.y) <= 1 for a, b in zip(stored[1:], items[1:], strict=True))
        mp.send("wp list")
        mp.expect(f"Requesting {len(items)} waypoints")
        out = tmp_path / "back.waypoints"
        time.sleep(0.5)
        mp.send(f"wp save {out}")
        mp.expect(f"Saved {len(items)} waypoints")
        back, orig = read_wpl(out), read_wpl(src)
        assert len(back) == len(orig)
        for b, o in zip(back[1:], orig[1:], strict=True):
            assert b[3] == o[3]  # command
            # mavwp saves with %f: 1e-6 degree steps
            assert b[8] == pytest.approx(o[8], abs=6e-7) and b[9] == pytest.approx(o[9], abs=6e-7)
            assert b[10] == pytest.approx(o[10], abs=1e-4)
        mp.send("mode auto")
        mp.expect("AUTO>")
        mp.send("arm throttle")
        mp.expect("ARMED")
        emu.wait_until(lambda s: s.mission_finished and s.landed and not s.armed, timeout_s=60)
        mp.expect("DISARMED")
    finally:
        mp.close()
    assert emu.snapshot().reached_seqs == tuple(range(1, len(items)))
    assert emu.errors == 0
