"""Real parsers read our files: MAVSDK's QGC-plan import, pymavlink's mavwp, MAVProxy's ``wp load``.

MAVSDK needs a connected system before it imports a plan (and inserts the
home slot only when that system is ArduPilot), so it connects to the bundled
emulator over loopback UDP.  MAVProxy uploads each loaded file to the emulator,
and the test compares what the emulator stored with the file.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mavsurv.mission import formats
from mavsurv.mission.items import GLOBAL_FRAMES, MavCmd, same_frame
from mavsurv.mission.storage import stored_item


def _f32(v: float) -> float:
    """What a float param becomes on the way through a C float (MAVSDK's and MAVLink's storage)."""
    return struct.unpack("<f", struct.pack("<f", v))[0]


def _same_num(a: float, b: float) -> bool:
    return (a != a and b != b) or _f32(a) == _f32(b)


@pytest.fixture(scope="module", params=["px4", "ardupilot"])
def mavsdk_link(request):
    """(autopilot, MissionRaw) connected to an emulator of that autopilot."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw

    from mavsurv.emulator import Emulator

    autopilot = request.param
    with Emulator(autopilot=autopilot) as emu:
        drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            drone.add_any_connection(f"udpout://{emu.address}")
            system = drone.first_autopilot(15.0)
            assert system is not None, "MAVSDK saw no autopilot heartbeat from the emulator"
            yield autopilot, MissionRaw(system)
        finally:
            drone.destroy()


def test_mavsdk_imports_every_exported_plan(mavsdk_link, missions, tmp_path):
    autopilot, raw = mavsdk_link
    checked = 0
    for label, m in missions:
        if m.autopilot != autopilot:
            continue
        path = tmp_path / f"{label}.plan"
        formats.write(path, m)
        got = raw.import_qgroundcontrol_mission(str(path))
        items = got.mission_items
        assert len(items) == len(m.items), label
        for ours, theirs in zip(m.items, items, strict=True):
            where = f"{label} seq {ours.seq}"
            assert theirs.seq == ours.seq and theirs.command == ours.command, where
            assert same_frame(theirs.frame, ours.frame), where
            assert abs(theirs.x - ours.x) <= 1 and abs(theirs.y - ours.y) <= 1, where  # within 1e-7 deg
            assert theirs.autocontinue == ours.autocontinue, where
            for k in ("param1", "param2", "param3", "param4", "z"):
                assert _same_num(getattr(theirs, k), getattr(ours, k)), f"{where} {k}"
            if ours.command == MavCmd.DO_JUMP:  # the jump lands on the same item
                assert items[int(theirs.param1)].command == m.items[int(ours.param1)].command, where
        fence = got.geofence_items
        assert len(fence) == len(m.fence), label
        for ours, theirs in zip(m.fence, fence, strict=True):
            assert (theirs.command, theirs.param1, theirs.mission_type) == (ours.command, ours.param1, 1), label
            assert abs(theirs.x - ours.x) <= 1 and abs(theirs.y - ours.y) <= 1, label
        assert list(got.rally_items) == []
        checked += 1
    assert checked >= 6


def test_mavsdk_reads_the_qgc_layout_fixture(mavsdk_link):
    autopilot, raw = mavsdk_link
    path = Path(__file__).resolve().parent / "data" / "qgc-layout.plan"
    ours = formats.read(path, autopilot=autopilot)
    got = raw.import_qgroundcontrol_mission(str(path))
    assert [it.command for it in got.mission_items] == [it.command for it in ours.items]
    assert [(it.x, it.y) for it in got.mission_items] == [(it.x, it.y) for it in ours.items]
    assert [(it.command, it.x, it.y) for it in got.geofence_items] == [(it.command, it.x, it.y) for it in ours.fence
                                                                       if it.command != MavCmd.NAV_FENCE_RETURN_POINT]


def test_pymavlink_mavwp_loads_every_waypoints_file(missions, tmp_path):
    from pymavlink import mavwp  # after the dialect: mavwp builds MAVLink 2 items only if mavutil is v2

    from mavsurv.wire.dialect import mavutil  # sets MAVLINK20 before pymavlink is imported

    assert mavutil is not None
    for label, m in missions:
        path = tmp_path / f"{label}.waypoints"
        formats.write(path, m)
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(path))
        expected = formats.loads(path.read_text(encoding="utf-8"), "wpl", autopilot="ardupilot").items
        assert n == loader.count() == len(expected), label
        for k, ours in enumerate(expected):
            wp = loader.wp(k)
            where = f"{label} row {k}"
            assert (wp.seq, wp.command, wp.autocontinue) == (ours.seq, ours.command, ours.autocontinue), where
            assert same_frame(wp.frame, ours.frame), where
            if ours.frame in GLOBAL_FRAMES:
                assert round(wp.x * 1e7) == ours.x and round(wp.y * 1e7) == ours.y, where
            else:  # x/y are plain numbers (e.g. DO_DIGICAM_CONTROL's shoot and command id)
                assert (wp.x, wp.y) == (ours.x, ours.y), where
            for a, b in ((wp.param1, ours.param1), (wp.param2, ours.param2), (wp.param3, ours.param3),
                         (wp.param4, ours.param4), (wp.z, ours.z)):
                assert (a != a and b != b) or a == b, where


class _MavProxy:
    """A MAVProxy process driven over stdin, its output collected by a thread."""

    def __init__(self, address: str, state_dir: Path) -> None:
        exe = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
        self.lines: list[str] = []
        self.proc = subprocess.Popen(
            [sys.executable, exe, f"--master=udpout:{address}", f"--state-basedir={state_dir}",
             "--default-modules=wp", "--nowait"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            cwd=state_dir, env={**os.environ, "MAVLINK20": "1"},
        )
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    def count(self, text: str) -> int:
        return sum(text in ln for ln in list(self.lines))

    def wait_for(self, text: str, n: int, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.count(text) >= n:
                return True
            time.sleep(0.05)
        return False

    def send(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mavproxy_wp_load_uploads_every_waypoints_file(autopilot, missions, tmp_path):
    from mavsurv.emulator import Emulator

    files = []
    for label, m in missions:
        if m.autopilot == autopilot:
            path = tmp_path / f"{label}.waypoints"
            formats.write(path, m)
            files.append((label, path))
    assert len(files) >= 6
    with Emulator(autopilot=autopilot) as emu:
        mp = _MavProxy(emu.address, tmp_path)
        try:
            assert mp.wait_for("online system", 1, 30.0), "".join(mp.lines)[-2000:]
            time.sleep(1.0)  # let MAVProxy's own first mission download finish
            accepted = "Got MISSION_ACK: TYPE_MISSION: ACCEPTED"
            for label, path in files:
                done = mp.count(accepted)
                for _attempt in range(3):  # a load racing MAVProxy's own start-up fetch is lost: load again
                    mp.send(f"wp load {path}")
                    if mp.wait_for(accepted, done + 1, 20.0):
                        break
                else:
                    pytest.fail(f"{label}: MAVProxy did not upload: {''.join(mp.lines)[-2000:]}")
                rows = formats.loads(path.read_text(encoding="utf-8"), "wpl", autopilot="ardupilot").items
                stored = emu.mission()
                # MAVProxy uploads every row, row 0 included: on ArduPilot the vehicle keeps its own home
                # there; on PX4 row 0 becomes a real item (see docs/mission-files.md).
                assert len(stored) == len(rows), label
                first = 1 if autopilot == "ardupilot" else 0
                for sent, theirs in zip(rows[first:], stored[first:], strict=True):
                    ours = stored_item(sent, autopilot)  # what the autopilot keeps (mission/storage.py)
                    where = f"{label} seq {ours.seq}"
                    assert (theirs.seq, theirs.command) == (ours.seq, ours.command), where
                    assert same_frame(theirs.frame, ours.frame), where
                    # MAVProxy converts with int(lat * 1e7), which truncates: up to 1e-7 deg off
                    assert abs(theirs.x - ours.x) <= 1 and abs(theirs.y - ours.y) <= 1, where
                    assert _same_num(theirs.param1, ours.param1) and _same_num(theirs.param2, ours.param2), where
                    assert _same_num(theirs.z, ours.z), where
        finally:
            mp.close()
