"""``mavsurv emulate --vehicles N [--port-per-vehicle]``: the banner's addresses answer, option errors are one line."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.mission.items import MavMissionResult

from .conftest import FleetGcs, square_items

pytestmark = pytest.mark.timeout(90)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--vehicles", "0"], "--vehicles 0"),
        (["--vehicles", "251"], "--vehicles 251"),
        (["--vehicles", "2", "--sysid", "5"], "--sysid 5"),
        (["--vehicles", "3", "--nack-at", "0", "--fault-sysid", "4"], "--fault-sysid 4"),
        (["--swap-s", "10"], "--swap-s needs --endurance-s"),
        (["--endurance-s", "0"], "--endurance-s 0"),
        (["--vehicles", "2", "--reboot-at", "1"], "reboot_at"),
        (["--vehicles", "2", "--serial", "/dev/null"], "--serial"),
        (["--vehicles", "2", "--battery-failsafe", "pray"], "--battery-failsafe"),
    ],
)
def test_bad_fleet_options_exit_2_with_one_line(args, needle):
    result = CliRunner().invoke(main, ["emulate", *args])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("mavsurv: error:") and needle in lines[0], lines


def _start(args: list[str]) -> tuple[subprocess.Popen, list[str]]:
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from mavsurv.cli import main; sys.exit(main())", "emulate", *args],
        stderr=subprocess.PIPE, text=True, env=dict(os.environ),
    )
    assert proc.stderr is not None
    lines = [proc.stderr.readline()]
    if "--nack-at" in args or "--endurance-s" in args:  # a second line: faults, battery
        lines.append(proc.stderr.readline())
    return proc, lines


def _stop(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    return err


def test_emulate_vehicles_3_serves_three_system_ids_on_the_one_address_of_its_banner():
    proc, lines = _start(["--vehicles", "3", "--udpin", "127.0.0.1:0", "--speedup", "5", "--nack-at", "0",
                          "--fault-sysid", "2", "--endurance-s", "1200"])
    try:
        first = lines[0]
        assert "3 px4 vehicles sysid 1..3 on one port" in first, first
        m = re.search(r"--udp (127\.0\.0\.1:\d+), pymavlink udpout:\1\)", first)
        assert m, first
        assert "faults (sysid 2): nack_at=0" in lines[1] and "battery: 1200 s endurance" in lines[1], lines
        g1, g2 = FleetGcs(m[1], target=1), FleetGcs(m[1], target=2)
        seen = set()
        for _ in range(40):
            hb = g1.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
            if hb is not None:
                seen.add(hb.get_srcSystem())
        assert seen == {1, 2, 3}
        items = square_items("px4")
        assert g1.upload(items) == MavMissionResult.MAV_MISSION_ACCEPTED
        assert g2.upload(items) == MavMissionResult.MAV_MISSION_ERROR  # the one with the fault
        bs = g1.recv("BATTERY_STATUS", timeout_s=10.0)
        assert bs is not None and bs.battery_remaining == 100
        g1.close()
        g2.close()
        assert "stopped after" in _stop(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_emulate_port_per_vehicle_lists_one_address_per_vehicle_and_each_is_its_vehicle():
    proc, lines = _start(["--vehicles", "3", "--port-per-vehicle", "--udpin", "127.0.0.1:0", "--speedup", "5"])
    try:
        first = lines[0]
        found = re.findall(r"sysid (\d) on (127\.0\.0\.1:\d+)", first)
        assert [int(k) for k, _ in found] == [1, 2, 3] and len({a for _, a in found}) == 3, first
        assert "a port each (like SITL instances)" in first and "--udp HOST:PORT" in first
        for k, address in found:
            g = FleetGcs(address, target=int(k))
            assert g.hb.get_srcSystem() == int(k)
            g.close()
        assert "stopped after" in _stop(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
