"""Pre-flight parameter reads over real MAVLink against the emulator: nothing stalls on a parameter a vehicle lacks.

Counted on the vehicle's side: every PARAM_REQUEST_READ the emulator received, by name
(``Emulator.params.read_counts()``).  No wall time is asserted (the speed goal lives in
``benchmarks/bench_upload.py --startup``); what is asserted is that no read is sent more
than twice (once, and one re-send), that a vehicle answering 1 s late is still read, and
that each airframe is asked only for the parameters it has.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.emulator.params import ParamProfile
from mavsurv.link import LinkParams, VehicleLink

ROOT = Path(__file__).resolve().parents[2]
PLAN = ROOT / "missions" / "paper-6x6" / "paper-6x6.plan"
NOTE = "mavsurv: note: pre-flight: "


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def _notes(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith(NOTE)]


@pytest.mark.parametrize(("autopilot", "lines", "asked"), [
    ("px4", ["speed limit unknown: MPC_XY_VEL_MAX not on this vehicle; --max-speed-m-s (20 m/s) applies"],
     {"MPC_XY_VEL_MAX": 2}),
    ("ardupilot", ["speed limit unknown: WPNAV_SPEED / WP_SPD not on this vehicle; --max-speed-m-s (20 m/s) applies",
                   "acceptance radius unknown: WPNAV_RADIUS not on this vehicle; not checked"],
     {"WPNAV_SPEED": 2, "WP_SPD": 2, "WPNAV_RADIUS": 2}),
])
def test_a_vehicle_without_parameters_takes_the_upload_with_one_line_per_skipped_check(emulator, autopilot, lines,
                                                                                       asked):
    with emulator(autopilot=autopilot, profile=ParamProfile(params="none")) as emu:
        res = _invoke("upload", str(PLAN), "--udp", emu.address, "-q")
        assert res.exit_code == 0, res.stderr
        assert res.stdout.startswith(f"uploaded {23 + (autopilot == 'ardupilot')} mission items, verified, ")
        assert _notes(res.stderr) == [NOTE + ln for ln in lines]
        assert len(emu.mission(0)) == 23 + (autopilot == "ardupilot")
        # Each parameter asked for once and re-sent once, all of them in the same batch.
        assert emu.params.read_counts() == asked


def test_upload_start_reads_the_parameters_once_and_says_so_once(emulator):
    with emulator(autopilot="px4", speedup=20, profile=ParamProfile(params="none")) as emu:
        res = _invoke("upload", str(PLAN), "--udp", emu.address, "-q", "--start")
        assert res.exit_code == 0, res.stderr
        assert res.stdout.rstrip().endswith("; armed and started")
        assert len(_notes(res.stderr)) == 1
        assert emu.params.read_counts() == {"MPC_XY_VEL_MAX": 2}  # the check before --start re-reads none
        assert emu.snapshot().armed


def test_check_lists_a_skipped_check_and_passes(emulator):
    with emulator(autopilot="px4", profile=ParamProfile(params="none")) as emu:
        res = _invoke("check", str(PLAN), "--vehicle", emu.address)
        assert res.exit_code == 0, res.stdout
        out = res.stdout.splitlines()
        assert "  skip   speed limit unknown: MPC_XY_VEL_MAX not on this vehicle; --max-speed-m-s (20 m/s) applies" \
            in out
        assert "  ok     speed: 5 m/s (limit 20 m/s from --max-speed-m-s)" in out
        assert out[-1] == "0 errors: ready to upload"


def test_a_minimal_arducopter_is_checked_for_its_radius_and_skipped_for_its_speed(emulator):
    """--params minimal: WPNAV_RADIUS is there (the radius check runs), the speed limit is not."""
    with emulator(autopilot="ardupilot", profile=ParamProfile(params="minimal")) as emu:
        res = _invoke("check", str(PLAN), "--vehicle", emu.address)
        out = res.stdout.splitlines()
        assert res.exit_code == 0, res.stdout
        assert any(ln.startswith("  skip   speed limit unknown: WPNAV_SPEED / WP_SPD not on this vehicle") for ln in out)
        assert any(ln.startswith("  ok     acceptance radius: the vehicle's WPNAV_RADIUS") for ln in out), out


def test_a_vehicle_that_answers_after_1_s_is_still_read(emulator):
    with emulator(autopilot="px4", profile=ParamProfile(delay_s=1.0)) as emu:
        # Unread, the fallback of 3 m/s would refuse the mission's 5 m/s; read, the vehicle's 20 m/s passes it.
        res = _invoke("check", str(PLAN), "--vehicle", emu.address, "--max-speed-m-s", "3")
        out = res.stdout.splitlines()
        assert res.exit_code == 0, out
        assert "  ok     speed: 5 m/s (limit 20 m/s from the vehicle's MPC_XY_VEL_MAX)" in out, out
        assert not [ln for ln in out if ln.startswith("  skip")]
        assert set(emu.params.read_counts()) == {"MPC_XY_VEL_MAX"}
        assert emu.params.read_counts()["MPC_XY_VEL_MAX"] <= 2


@pytest.mark.parametrize(("autopilot", "vehicle", "asked", "speed_from"), [
    ("px4", "multicopter", {"MPC_XY_VEL_MAX"}, "MPC_XY_VEL_MAX"),
    ("px4", "fixed_wing", {"FW_AIRSPD_MAX"}, "FW_AIRSPD_MAX"),
    # WP_SPD is ArduCopter master's name for WPNAV_SPEED: asked in the same batch, not waited for.
    ("ardupilot", "multicopter", {"WPNAV_SPEED", "WP_SPD", "WPNAV_RADIUS"}, "WPNAV_SPEED"),
    # The emulator reports ArduPilot 4.5 (AUTOPILOT_VERSION): ArduPlane's AIRSPEED_MAX only, not ARSPD_FBW_MAX.
    ("ardupilot", "fixed_wing", {"AIRSPEED_MAX"}, "AIRSPEED_MAX"),
])
def test_each_airframe_is_asked_only_for_the_parameters_it_has(emulator, autopilot, vehicle, asked, speed_from):
    with emulator(autopilot=autopilot, profile=ParamProfile(vehicle=vehicle)) as emu:
        res = _invoke("check", str(PLAN), "--vehicle", emu.address)
        assert res.exit_code == 0, res.stdout
        counts = emu.params.read_counts()
        assert set(counts) == asked
        assert max(counts.values()) == 1  # all answered (or not waited for) at the first try
        assert any(ln.startswith("  ok     speed: ") and ln.endswith(f"from the vehicle's {speed_from})")
                   for ln in res.stdout.splitlines()), res.stdout
        if vehicle == "fixed_wing":
            assert not any(n.startswith(("MPC_", "WPNAV_")) for n in counts)


def test_the_emulator_tells_its_airframe_in_the_heartbeat(emulator):
    with emulator(autopilot="px4", profile=ParamProfile(vehicle="fixed_wing")) as emu, \
            VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10.0, params=LinkParams()) as link:
        assert link.vehicle_type == 1  # MAV_TYPE_FIXED_WING
        assert link.read_params([["MPC_XY_VEL_MAX"], ["FW_AIRSPD_MAX"]], wait_s=0.2).keys() == {"FW_AIRSPD_MAX"}
        assert emu.params.read_counts() == {"MPC_XY_VEL_MAX": 2, "FW_AIRSPD_MAX": 1}


def test_upload_still_refuses_two_vehicles_when_its_reads_run_inside_the_discovery_window(emulator):
    """upload reads the parameters while it listens for a second vehicle; two heard: refused, nothing uploaded."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with emulator(autopilot="px4", sysid=1, remote=("127.0.0.1", port)) as a, \
            emulator(autopilot="px4", sysid=2, remote=("127.0.0.1", port), profile=ParamProfile(params="none")) as b:
        res = _invoke("upload", str(PLAN), "--udpin", f"127.0.0.1:{port}", "-q")
        assert res.exit_code == 2, (res.stdout, res.stderr)
        assert res.stderr.strip() == (
            f"mavsurv: error: 2 vehicles heard at udpin 127.0.0.1:{port}: sysid 1 compid 1 (px4), "
            "sysid 2 compid 1 (px4); choose one with --target-sysid (and --target-compid)")
        assert a.mission(0) == b.mission(0) == ()


def test_clear_reads_no_parameter_and_set_param_of_an_absent_one_fails_at_once(emulator):
    with emulator(autopilot="ardupilot", profile=ParamProfile(params="none")) as emu:
        res = _invoke("clear", "--udp", emu.address, "-q")
        assert res.exit_code == 0, res.stderr
        assert emu.params.read_counts() == {}  # clear checks the vehicle's state only
        res = _invoke("upload", str(PLAN), "--udp", emu.address, "-q", "--set-param", "WPNAV_RADIUS=375")
        assert res.exit_code == 1
        assert res.stderr.strip().splitlines()[-1] == (
            f"mavsurv: error: timeout during parameter WPNAV_RADIUS at udp {emu.address}: "
            "no PARAM_VALUE: the vehicle has no parameter WPNAV_RADIUS")
        # The pre-flight batch asked for it (once, re-sent once); the set was not tried on top.
        assert emu.params.read_counts()["WPNAV_RADIUS"] == 2
        assert len(emu.mission(0)) <= 1  # nothing uploaded (ArduPilot keeps only its home slot)


def test_a_slow_link_stretches_the_wait_by_its_measured_round_trip(emulator):
    """0.3 s each way (0.6 s round trip, measured on the first request) plus 1 s in the parameter service: the
    answer comes 1.6 s after the read, past the 1.2 s a fast link waits, and is still taken."""
    with emulator(autopilot="px4", delay_s=0.3, profile=ParamProfile(delay_s=1.0)) as emu:
        res = _invoke("check", str(PLAN), "--vehicle", emu.address, "--max-speed-m-s", "3")
        out = res.stdout.splitlines()
        assert res.exit_code == 0, out
        assert "  ok     speed: 5 m/s (limit 20 m/s from the vehicle's MPC_XY_VEL_MAX)" in out, out
        assert emu.params.read_counts()["MPC_XY_VEL_MAX"] <= 2
