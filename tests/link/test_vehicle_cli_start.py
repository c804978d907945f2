"""`mavsurv upload --start` end to end on an emulator that has just booted, and `--set-param`.

plan -> upload -> verify -> start -> fly, on both flavours, from an emulator not yet
ready to arm (emulator/readiness.py).  The first test reproduces the reported defect:
`upload ... --autopilot ardupilot --start` failed read-back on param2 (3.75 -> 0.0)
against a real ArduCopter, which keeps no per-waypoint acceptance radius (facts §1.6a).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.mission.items import MavCmd

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "missions" / "paper-6x6.yaml"
HARBOUR = ROOT / "missions" / "harbour-8x8.yaml"


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_ardupilot_upload_start_passes_read_back_of_what_arducopter_keeps(emulator) -> None:
    # the defect: harbour-8x8's 15 m cells give waypoints a 3.75 m acceptance radius, which ArduCopter drops
    with emulator(autopilot="ardupilot", speedup=50) as emu:
        res = _invoke("upload", "--grid", str(HARBOUR), "--udp", emu.address, "--autopilot", "ardupilot",
                      "--method", "exact", "--start", "-q")
        assert res.exit_code == 0, res.stderr
        assert "verified" in res.stdout and res.stdout.rstrip().endswith("; armed and started")
        assert ("ArduCopter keeps no acceptance radius per waypoint" in res.stderr
                and "--set-param WPNAV_RADIUS=375 for 3.75 m" in res.stderr), res.stderr
        stored = emu.mission()
        waypoints = [it for it in stored[1:] if it.command == MavCmd.NAV_WAYPOINT]
        assert waypoints and all(it.param2 == 0.0 and it.frame == 3 for it in waypoints)
        assert stored[-1].command == MavCmd.NAV_LAND and stored[-1].param4 == 1.0  # its NaN yaw reads back +1
        assert emu.wait_until(lambda s: len(s.reached_seqs) >= 3, timeout_s=30).mode == "AUTO"


def test_set_param_sets_wpnav_radius_with_read_back(emulator) -> None:
    with emulator(autopilot="ardupilot", speedup=50) as emu:
        res = _invoke("upload", "--grid", str(HARBOUR), "--udp", emu.address, "--method", "exact",
                      "--set-param", "WPNAV_RADIUS=375", "--set-param", "WPNAV_SPEED=800", "-q")
        assert res.exit_code == 0, res.stderr
        assert "set WPNAV_RADIUS = 375 (read back)" in res.stderr
        assert "set WPNAV_SPEED = 800 (read back)" in res.stderr
        assert "note:" not in res.stderr  # the radius is taken care of
        assert emu.nav.params.acceptance_radius_m == 3.75 and emu.nav.params.cruise_speed_m_s == 8.0


@pytest.mark.parametrize(("value", "message"), [
    ("WPNAV_RADIUS", "expected NAME=VALUE"), ("WPNAV_RADIUS=fast", "expected NAME=VALUE"),
    ("=3", "expected NAME=VALUE"), ("A_NAME_THAT_IS_TOO_LONG=1", "expected NAME=VALUE"),
])
def test_malformed_set_param_is_a_usage_error(value: str, message: str) -> None:
    res = _invoke("upload", str(ROOT / "missions" / "paper-6x6" / "paper-6x6.plan"), "--udp", "127.0.0.1:9", "--set-param", value)
    assert res.exit_code == 2 and message in res.stderr and "Traceback" not in res.stderr


def test_an_unknown_parameter_is_one_line_exit_1(emulator) -> None:
    with emulator(autopilot="px4") as emu:
        res = _invoke("upload", "--grid", str(PAPER), "--udp", emu.address, "--method", "exact",
                      "--set-param", "NO_SUCH_PARAM=1", "--retries", "1", "-q")
        assert res.exit_code == 1
        assert res.stderr.strip().splitlines()[-1].startswith("mavsurv: error: ")
        assert "no parameter NO_SUCH_PARAM" in res.stderr
        assert emu.mission() == ()  # nothing uploaded after the failure


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_plan_upload_verify_start_fly_on_a_freshly_booted_vehicle(emulator, autopilot: str, tmp_path) -> None:
    res = _invoke("plan", "--grid", str(PAPER), "--method", "exact", "--autopilot", autopilot, "--out", str(tmp_path))
    assert res.exit_code == 0, res.stderr
    plan_file = tmp_path / "paper-6x6.plan"
    settle = 0.1 if autopilot == "px4" else 0.0  # PX4 marks a new mission valid ~0.1 s after its ACK
    # the vehicle boots now: not ready to arm for 3 s
    with emulator(autopilot=autopilot, speedup=60, prearm_s=3.0, mission_settle_s=settle) as emu:
        res = _invoke("upload", str(plan_file), "--udp", emu.address, "--start", "--ready-timeout-s", "60", "-q")
        assert res.exit_code == 0, res.stderr
        assert "to be ready to arm (" in res.stderr  # it waited, and said why
        assert emu.real_elapsed_s >= 3.0
        state = emu.wait_until(lambda s: s.mission_finished and s.landed and not s.armed, timeout_s=60)
        n_items = len(emu.mission())
    first = 1 if autopilot == "ardupilot" else 0
    assert state.reached_seqs[0] == first
    assert set(state.reached_seqs) >= {it for it in range(first, n_items) if it != first + 1}  # speed item: no reach


def test_ready_timeout_gives_up_with_the_reason(emulator) -> None:
    with emulator(autopilot="px4", prearm_s=60.0) as emu:
        res = _invoke("upload", "--grid", str(PAPER), "--udp", emu.address, "--method", "exact",
                      "--start", "--ready-timeout-s", "1", "-q")
        assert res.exit_code == 1
        assert res.stderr.strip().splitlines()[-1] == (
            "mavsurv: error: vehicle refused arm with MAV_RESULT_TEMPORARILY_REJECTED: "
            "Arming denied: Resolve system health failures first (not ready after 1 s)")
        assert not emu.snapshot().armed
