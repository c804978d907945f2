"""Which parameters the pre-flight checks read per autopilot and airframe, and what a missing one does (pure)."""

from __future__ import annotations

import math

from mavsurv.mission import preflight as pf
from mavsurv.mission import vehicle_params as vp
from mavsurv.mission.items import MavCmd, Mission, MissionItem, deg_to_e7

HOME = (47.397742, 8.545594, 488.0)


def _names(autopilot: str, mav_type: int, version: tuple[int, int] | None = None) -> set[str]:
    return {n.name for cp in vp.check_params(autopilot, mav_type, version) for n in cp.names}


def test_the_airframe_decides_the_names():
    assert _names("px4", 2) == {"MPC_XY_VEL_MAX"}  # quadrotor
    assert _names("px4", 1) == {"FW_AIRSPD_MAX"}  # fixed wing: no MPC_*
    assert _names("px4", 22) == {"FW_AIRSPD_MAX"}  # VTOL fixed-rotor
    assert _names("ardupilot", 13) == {"WPNAV_SPEED", "WP_SPD", "WPNAV_RADIUS"}  # hexarotor
    assert _names("ardupilot", 1) == {"AIRSPEED_MAX", "ARSPD_FBW_MAX"}  # ArduPlane: no WPNAV_*
    assert _names("ardupilot", 10) == {"WP_SPEED"}  # Rover
    assert _names("ardupilot", 0) == _names("generic", 2) == set()  # nothing known: nothing asked


def test_a_known_firmware_version_picks_the_name_it_has():
    assert _names("ardupilot", 1, (4, 6)) == {"AIRSPEED_MAX"}
    assert _names("ardupilot", 1, (4, 4)) == {"ARSPD_FBW_MAX"}
    assert _names("px4", 10, (1, 15)) == {"GND_SPEED_MAX"}
    assert _names("px4", 10, (1, 16)) == {"RO_SPEED_LIM", "GND_SPEED_MAX"}
    assert vp.firmware_version((4 << 24) | (5 << 16) | 255) == (4, 5)
    assert vp.firmware_version(0) is None


def _mission(speed_m_s: float = 5.0) -> Mission:
    items = (MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=20.0,
                         param4=math.nan),
             MissionItem(seq=1, command=MavCmd.DO_CHANGE_SPEED, param1=1.0, param2=speed_m_s),
             MissionItem(seq=2, command=MavCmd.NAV_WAYPOINT, param2=2.0, x=deg_to_e7(HOME[0]),
                         y=deg_to_e7(HOME[1] + 2e-4), z=20.0))
    return Mission(items=items, home_lat_deg=HOME[0], home_lon_deg=HOME[1], home_alt_m=HOME[2], name="t")


def test_a_missing_speed_parameter_skips_the_vehicle_limit_and_keeps_the_fallback():
    facts = pf.VehicleFacts(home=HOME, autopilot="px4", vehicle_type=1, missing=frozenset({"FW_AIRSPD_MAX"}))
    found = pf.check_mission(_mission(25.0), facts)
    assert [f.line() for f in pf.skipped(found)] == [
        "speed limit unknown: FW_AIRSPD_MAX not on this vehicle; --max-speed-m-s (20 m/s) applies"]
    # Skipped is not failed, but the fallback limit still refuses 25 m/s.
    assert [f.line() for f in pf.errors(found)] == ["speed: item 1 asks for 25 m/s, above 20 m/s (--max-speed-m-s)"]


def test_the_fixed_wing_limit_comes_from_its_own_parameter():
    facts = pf.VehicleFacts(home=HOME, autopilot="ardupilot", vehicle_type=1, params={"AIRSPEED_MAX": 22.0})
    assert pf.speed_limit(facts, pf.Limits()) == (22.0, "the vehicle's AIRSPEED_MAX")
    # A multicopter parameter on a fixed wing is not its limit.
    facts = pf.VehicleFacts(home=HOME, autopilot="px4", vehicle_type=1, params={"MPC_XY_VEL_MAX": 3.0})
    assert pf.speed_limit(facts, pf.Limits()) == (20.0, "--max-speed-m-s")


def test_arducopter_master_names_count_in_their_own_units():
    facts = pf.VehicleFacts(home=HOME, autopilot="ardupilot", params={"WP_SPD": 7.5},
                            missing=frozenset({"WPNAV_SPEED", "WPNAV_RADIUS"}))
    assert pf.speed_limit(facts, pf.Limits()) == (7.5, "the vehicle's WP_SPD")
    found = pf.check_mission(_mission(5.0), facts)
    assert [f.line() for f in pf.skipped(found)] == [
        "acceptance radius unknown: WPNAV_RADIUS not on this vehicle; not checked"]
    assert not pf.errors(found)


def test_offline_checks_skip_nothing():
    facts = pf.VehicleFacts.offline(_mission())
    assert not pf.skipped(pf.check_mission(_mission(), facts))
