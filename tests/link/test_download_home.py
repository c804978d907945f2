"""`mavsurv download` records the vehicle's own home: asked for with HOME_POSITION, never made up."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.mission import formats
from mavsurv.mission.items import MavCmd, MavFrame, deg_to_e7
from mavsurv.wire.dialect import mavlink, mavutil

# Away from the missions' own positions (conftest.HOME), so a home taken from an item would show.
EMU_HOME = (-35.3632621, 149.1652374, 584.19)


def _download(address: str, out: Path) -> tuple[int, str, str]:
    res = CliRunner().invoke(main, ["download", "--udp", address, "-o", str(out), "-q"], catch_exceptions=False)
    return res.exit_code, res.stdout, res.stderr


def _planned_home(path: Path) -> list[float]:
    return json.loads(path.read_text())["mission"]["plannedHomePosition"]


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_plan_home_is_the_vehicles_home_with_and_without_a_mission(emulator, make_mission, tmp_path,
                                                                   autopilot: str) -> None:
    src = tmp_path / "m.plan"
    formats.write(src, make_mission(autopilot))
    # speedup 1: HOME_POSITION streams only every 2 s, so it has to be asked for
    with emulator(autopilot=autopilot, home=EMU_HOME) as emu:
        # the vehicle is deliberately 16,500 km from the mission: lift the first-waypoint check
        res = CliRunner().invoke(main, ["upload", str(src), "--udp", emu.address, "-q", "--max-first-wp-m", "2e7"])
        assert res.exit_code == 0, res.stderr
        homes = []
        for name in ("with-mission", "after-clear"):
            out = tmp_path / f"{name}.plan"
            code, stdout, stderr = _download(emu.address, out)
            assert code == 0, stderr
            assert stdout.startswith("downloaded ")
            homes.append(_planned_home(out))
            assert CliRunner().invoke(main, ["clear", "--udp", emu.address]).exit_code == 0
    for lat, lon, alt in homes:
        assert (lat, lon) == pytest.approx(EMU_HOME[:2], abs=1e-7)
        assert alt == pytest.approx(EMU_HOME[2], abs=0.01)


@contextmanager
def _vehicle_without_home(autopilot: int, items: list[tuple[float, float, float]]) -> Iterator[str]:
    """A MAVLink peer on loopback that has a mission (``items`` as seq 0..) but never sends HOME_POSITION.

    It refuses every command (MAV_RESULT_UNSUPPORTED), like a vehicle without a GPS home.
    """
    conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1)
    port = conn.port.getsockname()[1]
    stop = threading.Event()

    def serve() -> None:
        last_hb = 0.0
        while not stop.is_set():
            if conn.clients and time.monotonic() - last_hb > 0.5:
                last_hb = time.monotonic()
                conn.mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, autopilot, 0, 0, mavlink.MAV_STATE_STANDBY)
            msg = conn.recv_match(blocking=True, timeout=0.05)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "MISSION_REQUEST_LIST":
                conn.mav.mission_count_send(255, 190, len(items), msg.mission_type)
            elif kind == "MISSION_REQUEST_INT" and msg.seq < len(items):
                lat, lon, alt = items[msg.seq]
                conn.mav.mission_item_int_send(255, 190, msg.seq, MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, 0, 1,
                                               0, 0, 0, 0, deg_to_e7(lat), deg_to_e7(lon), alt,
                                               msg.mission_type)
            elif kind == "COMMAND_LONG":
                conn.mav.command_ack_send(msg.command, mavlink.MAV_RESULT_UNSUPPORTED)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"127.0.0.1:{port}"
    finally:
        stop.set()
        thread.join(5)
        conn.close()


def test_no_home_from_the_vehicle_is_one_error_and_no_file(tmp_path) -> None:
    out = tmp_path / "dl.plan"
    with _vehicle_without_home(mavlink.MAV_AUTOPILOT_PX4, []) as address:
        code, stdout, stderr = _download(address, out)
    assert code == 1 and stdout == ""
    assert stderr == (f"mavsurv: error: timeout during home position at udp {address}: the vehicle sent no "
                      "HOME_POSITION in 2 s (asked with MAV_CMD_REQUEST_MESSAGE and MAV_CMD_GET_HOME_POSITION; "
                      "has it a GPS fix?), so its home is unknown\n")
    assert not out.exists()


def test_ardupilot_without_home_position_falls_back_to_its_home_item(tmp_path) -> None:
    out = tmp_path / "dl.plan"
    home = (-35.3632621, 149.1652374, 584.19)
    with _vehicle_without_home(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, [home, (-35.363, 149.166, 20.0)]) as address:
        code, _, stderr = _download(address, out)
    assert code == 0, stderr
    lat, lon, alt = _planned_home(out)
    assert (lat, lon) == pytest.approx(home[:2], abs=1e-7) and alt == pytest.approx(home[2], abs=0.01)
