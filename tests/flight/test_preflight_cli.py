"""Pre-flight checks through the real CLI against the real emulator: refused missions are never uploaded."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.link import LinkParams, VehicleLink
from mavsurv.mission import formats
from mavsurv.mission.items import MavCmd, MavFrame, Mission, MissionItem, deg_to_e7

ROOT = Path(__file__).resolve().parents[2]
NOFLY = ROOT / "missions" / "nofly-6x6.yaml"
HOME = (47.397742, 8.545594, 488.0)


@pytest.fixture
def emulator():
    """A factory of emulators on ephemeral loopback ports, home at HOME by default."""
    from contextlib import contextmanager

    from mavsurv.emulator import Emulator

    @contextmanager
    def make(**kw):
        kw.setdefault("home", HOME)
        with Emulator(**kw) as emu:
            yield emu

    return make


def _invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def _mission(lat_deg: float = HOME[0], lon_deg: float = HOME[1], alt_m: float = 20.0, hold_s: float = 0.0,
             n: int = 3) -> Mission:
    """Takeoff at (lat, lon), ``n`` waypoints 15 m apart eastward from (lat, lon) at ``alt_m``, land."""
    items = [MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(lat_deg), y=deg_to_e7(lon_deg), z=20.0,
                         param4=math.nan)]
    for i in range(n):
        items.append(MissionItem(seq=len(items), command=MavCmd.NAV_WAYPOINT, param1=hold_s, param2=2.0,
                                 x=deg_to_e7(lat_deg), y=deg_to_e7(lon_deg + 2e-4 * (i + 1)), z=alt_m))
    items.append(MissionItem(seq=len(items), command=MavCmd.NAV_LAND, x=items[-1].x, y=items[-1].y, z=0.0))
    return Mission(items=tuple(items), home_lat_deg=HOME[0], home_lon_deg=HOME[1], home_alt_m=HOME[2],
                   name="pf")


def _refused(res, *needles: str) -> list[str]:
    assert res.exit_code == 1, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    failed = [ln for ln in lines if ln.startswith("mavsurv: error: pre-flight check failed: ")]
    assert failed and len(failed) == len([ln for ln in lines if "error" in ln]), lines
    for needle in needles:
        assert any(needle in ln for ln in failed), (needle, failed)
    assert "uploaded" not in res.stdout
    return failed


@pytest.mark.parametrize(("mission_kw", "needles"), [
    # a mission planned in Paris, the vehicle's home in Zurich: 487 km
    ({"lat_deg": 48.8566, "lon_deg": 2.3522}, ("first waypoint: item 0 is 487,", "farther than 900 m",
                                               "(--max-first-wp-m; PX4 MIS_DIST_1WP)")),
    ({"alt_m": -50.0}, ("altitude: item 1 at -50 m relative to home is below 2 m (--min-alt-m)",)),
    ({"hold_s": 1e9}, ("hold: item 1 holds 1e+09 s, longer than 600 s (--max-hold-s)",)),
])
def test_bad_mission_files_are_refused_and_nothing_is_uploaded(emulator, tmp_path, mission_kw, needles):
    path = tmp_path / "bad.plan"
    formats.write(path, _mission(**mission_kw))
    with emulator(autopilot="px4") as emu:
        before = emu.mission(0)
        res = _invoke("upload", str(path), "--udp", emu.address, "-q", "--start")
        _refused(res, *needles)
        assert emu.mission(0) == before == ()
        assert not emu.snapshot().armed


def test_first_waypoint_is_measured_from_the_vehicles_home(emulator, tmp_path):
    """A mission planned at home H is refused by a vehicle whose home is 2 km away (its home decides)."""
    path = tmp_path / "ok.plan"
    formats.write(path, _mission())
    with emulator(autopilot="px4", home=(HOME[0] + 0.018, HOME[1], HOME[2])) as emu:
        res = _invoke("upload", str(path), "--udp", emu.address, "-q")
        failed = _refused(res, "first waypoint: item 0 is 2,002 m from home, farther than 900 m")
        assert len(failed) == 1
        assert emu.mission(0) == ()
        res = _invoke("upload", str(path), "--udp", emu.address, "-q", "--max-first-wp-m", "2500")
        assert res.exit_code == 0, res.stderr
        assert len(emu.mission(0)) == 5


@pytest.mark.parametrize(("flag", "value", "needle"), [
    ("--speed-m-s", "500", "speed: item 1 asks for 500 m/s, above 20 m/s (the vehicle's MPC_XY_VEL_MAX)"),
    ("--altitude-m", "20000", "altitude: item 0 at 20000 m relative to home is above 120 m (--max-alt-m)"),
    ("--hold-s", "1e9", "hold: item 6 holds 1e+09 s, longer than 600 s (--max-hold-s)"),
])
def test_bad_builder_flags_are_refused_before_upload(emulator, flag, value, needle):
    with emulator(autopilot="px4") as emu:
        res = _invoke("upload", "--grid", str(NOFLY), "--method", "exact", "--udp", emu.address, "-q",
                      "--camera", "none", "--start", flag, value)
        _refused(res, needle)
        assert emu.mission(0) == ()
        assert not emu.snapshot().armed


def test_ardupilot_speed_limit_comes_from_wpnav_speed(emulator):
    """The emulated ArduCopter's WPNAV_SPEED is 1000 cm/s: 12 m/s is refused, 9 m/s accepted."""
    with emulator(autopilot="ardupilot") as emu:
        before = emu.mission(0)  # ArduPilot's home slot
        res = _invoke("upload", "--grid", str(NOFLY), "--method", "exact", "--udp", emu.address, "-q",
                      "--speed-m-s", "12")
        _refused(res, "above 10 m/s (the vehicle's WPNAV_SPEED)")
        assert emu.mission(0) == before
        res = _invoke("check", "--grid", str(NOFLY), "--vehicle", emu.address, "--speed-m-s", "9")
        assert res.exit_code == 0, res.stdout
        assert "ok     speed: 9 m/s (limit 10 m/s from the vehicle's WPNAV_SPEED)" in res.stdout
        assert emu.mission(0) == before  # check never uploads


def test_ardupilot_wpnav_radius_wider_than_the_capped_radius_is_refused(emulator):
    """ArduCopter switches at WPNAV_RADIUS whatever param2 says: wider than the mission's radius is refused."""
    from pymavlink import mavutil

    with emulator(autopilot="ardupilot") as emu:
        before = emu.mission(0)

        def set_radius(cm: float) -> None:
            with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10.0, params=LinkParams()) as link:
                link._conn.mav.param_set_send(link.target_system, link.target_component, b"WPNAV_RADIUS", cm,
                                              mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
                assert link.recv(["PARAM_VALUE"], timeout_s=5.0).param_value == cm

        set_radius(900.0)
        res = _invoke("upload", "--grid", str(NOFLY), "--method", "exact", "--udp", emu.address, "-q",
                      "--camera", "none")
        _refused(res, "acceptance radius: the vehicle's WPNAV_RADIUS 9 m is wider than the 5 m item 3 asks for "
                      "(ArduCopter ignores param2: set WPNAV_RADIUS to 500 cm or less)")
        assert emu.mission(0) == before
        set_radius(500.0)
        res = _invoke("check", "--grid", str(NOFLY), "--vehicle", emu.address, "--camera", "none")
        assert res.exit_code == 0, res.stdout
        assert "  ok     acceptance radius: the vehicle's WPNAV_RADIUS 5 m is within the mission's 5 m" \
            in res.stdout.splitlines(), res.stdout
        assert res.stdout.startswith(f"pre-flight check of {NOFLY} (ardupilot, 19 items) against the vehicle")


def _flying(emu) -> Mission:
    """Upload a long mission to ``emu`` and start it; return once the vehicle is armed and above 5 m."""
    mission = _mission(n=6, hold_s=30.0)
    with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10.0, params=LinkParams()) as link:
        link.upload(mission)
        link.start(arm_timeout_s=30.0)
    emu.wait_until(lambda s: s.armed and s.rel_alt_m > 5.0, timeout_s=60.0)
    return mission


def test_armed_flying_vehicle_refuses_upload_and_clear_unless_forced(emulator, tmp_path):
    new = tmp_path / "new.plan"
    formats.write(new, replace(_mission(n=2), name="new"))
    with emulator(autopilot="px4", speedup=5) as emu:
        _flying(emu)
        flown = emu.mission(0)
        res = _invoke("upload", str(new), "--udp", emu.address, "-q")
        _refused(res, "vehicle state: the vehicle is armed and in the air: uploading would replace its mission "
                      "(--force overrides)")
        assert emu.mission(0) == flown
        res = _invoke("clear", "--udp", emu.address)
        _refused(res, "vehicle state: the vehicle is armed and in the air: clearing would remove its mission")
        assert emu.mission(0) == flown
        res = _invoke("upload", str(new), "--udp", emu.address, "-q", "--force")
        assert res.exit_code == 0, res.stderr
        assert len(emu.mission(0)) == 4 != len(flown)
        res = _invoke("clear", "--udp", emu.address, "--force")
        assert res.exit_code == 0, res.stderr
        assert emu.mission(0) == ()


def test_check_lists_findings_offline(tmp_path):
    path = tmp_path / "low.plan"
    formats.write(path, _mission(alt_m=-50.0))
    res = _invoke("check", str(path))
    assert res.exit_code == 1
    lines = res.stdout.splitlines()
    assert lines[0] == f"pre-flight check of {path} (px4, 5 items) against its planned home:"
    assert "  ERROR  altitude: item 1 at -50 m relative to home is below 2 m (--min-alt-m) (and 2 more items)" in lines
    assert lines[-1] == "1 error"
    res = _invoke("check", str(path), "--min-alt-m", "-60")
    assert res.exit_code == 0 and res.stdout.splitlines()[-1] == "0 errors: ready to upload"


def test_mission_time_budget(tmp_path):
    path = tmp_path / "m.plan"
    formats.write(path, _mission(hold_s=100.0))
    res = _invoke("check", str(path), "--max-flight-s", "200")
    assert res.exit_code == 1
    assert any(ln.startswith("  ERROR  mission time: about 3") and "(--max-flight-s)" in ln
               for ln in res.stdout.splitlines())
    assert _invoke("check", str(path), "--max-flight-s", "400").exit_code == 0


def test_frame_amsl_altitudes_are_relative_to_home(tmp_path):
    m = _mission()
    items = tuple(replace(it, frame=MavFrame.GLOBAL_INT, z=it.z + HOME[2]) if it.command == MavCmd.NAV_WAYPOINT
                  else it for it in m.items)
    path = tmp_path / "amsl.plan"
    formats.write(path, replace(m, items=items))
    res = _invoke("check", str(path))
    assert res.exit_code == 0, res.stdout
    assert "  ok     altitude: 20..20 m relative to home (limits 2..120 m)" in res.stdout.splitlines()


def test_leg_length_limit(tmp_path):
    path = tmp_path / "m.plan"
    formats.write(path, _mission(n=3))  # waypoints 2e-4 deg (15 m) apart
    res = _invoke("check", str(path), "--max-leg-m", "10")
    assert res.exit_code == 1
    assert any(ln == "  ERROR  leg length: items 0 -> 1 are 15 m apart, more than 10 m (--max-leg-m) (and 2 more legs)"
               for ln in res.stdout.splitlines()), res.stdout


def test_fly_runs_the_checks_before_starting_the_emulator():
    res = _invoke("fly", "--grid", str(NOFLY), "--method", "exact", "--speed-m-s", "500", "-q")
    failed = _refused(res, "speed: item 1 asks for 500 m/s, above 20 m/s (--max-speed-m-s)")
    assert len(failed) == 1 and "flight time" not in res.stdout


@pytest.mark.parametrize("args", [["--min-alt-m", "200"], ["--max-first-wp-m", "0"], ["--max-hold-s", "nan"]])
def test_nonsense_limits_are_usage_errors(args):
    res = _invoke("check", "--grid", str(NOFLY), *args)
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mavsurv: error: "), lines


def test_set_param_counts_in_the_check_and_is_not_applied_when_refused(emulator):
    with emulator(autopilot="ardupilot") as emu:
        before = emu.mission(0)
        res = _invoke("upload", "--grid", str(NOFLY), "--method", "exact", "--udp", emu.address, "-q",
                      "--camera", "none", "--set-param", "WPNAV_RADIUS=900")
        _refused(res, "acceptance radius: the vehicle's WPNAV_RADIUS 9 m is wider than the 5 m item 3 asks for")
        assert emu.mission(0) == before
        assert emu.params.get(emu.params.index_of("WPNAV_RADIUS"))[1] == 200.0  # not set: refused first
        res = _invoke("upload", "--grid", str(NOFLY), "--method", "exact", "--udp", emu.address, "-q",
                      "--camera", "none", "--set-param", "WPNAV_RADIUS=400")
        assert res.exit_code == 0, res.stderr
        assert emu.params.get(emu.params.index_of("WPNAV_RADIUS"))[1] == 400.0
        assert len(emu.mission(0)) == 19
