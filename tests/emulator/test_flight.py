"""Pure flight: point-mass dynamics and mission execution, stepped directly (no sockets)."""

from __future__ import annotations

import math

import pytest

from mavsurv.emulator.commands import CommandHandler
from mavsurv.emulator.dynamics import Body, Geo, Limits, step
from mavsurv.emulator.nav_state import ACCEPTED, DENIED, FAILED, UNSUPPORTED, Reached
from mavsurv.emulator.navigator import Navigator
from mavsurv.emulator.params import Params
from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, deg_to_e7

GEO = Geo(lat_deg=47.397742, lon_deg=8.545594, alt_m=488.0)
NAN = math.nan


# ------------------------------------------------------------------ dynamics
def test_point_mass_respects_speed_acceleration_and_climb_limits_and_stops_on_target():
    lim = Limits(max_speed_m_s=8.0, accel_m_s2=2.0, climb_m_s=1.5, descend_m_s=1.0, vert_accel_m_s2=1.0)
    b = Body(u_m=0.0)
    dt = 0.05
    prev = b
    max_speed = max_climb = max_acc = 0.0
    for _ in range(int(120 / dt)):
        b = step(b, (200.0, -50.0, 30.0), 12.0, dt, lim)
        max_speed = max(max_speed, b.ground_speed_m_s)
        max_climb = max(max_climb, b.vu_m_s)
        max_acc = max(max_acc, abs(b.ve_m_s - prev.ve_m_s) / dt, abs(b.vn_m_s - prev.vn_m_s) / dt)
        prev = b
    assert max_speed <= 8.0 + 1e-9
    assert max_climb <= 1.5 + 1e-9
    assert max_acc <= 2.0 + 1e-6
    assert math.hypot(b.e_m - 200.0, b.n_m + 50.0) < 0.01 and abs(b.u_m - 30.0) < 0.01
    assert b.ground_speed_m_s < 0.01


def test_point_mass_brakes_without_target_and_never_goes_below_ground():
    lim = Limits()
    b = Body(u_m=1.0, ve_m_s=5.0, vu_m_s=-1.0)
    for _ in range(400):
        b = step(b, None, 5.0, 0.05, lim)
    assert b.ground_speed_m_s == 0.0
    b = Body(u_m=0.5)
    for _ in range(200):
        b = step(b, (0.0, 0.0, -10.0), 5.0, 0.05, lim)
    assert b.u_m == 0.0


def test_geo_round_trip_is_centimetre_exact():
    lat, lon = GEO.to_latlon(300.0, -120.0)
    e, n = GEO.to_enu(lat, lon)
    assert abs(e - 300.0) < 1e-6 and abs(n + 120.0) < 1e-6
    with pytest.raises(ValueError, match="latitude"):
        Geo(lat_deg=91.0, lon_deg=0.0)


# ----------------------------------------------------------------- navigator
def at(e: float, n: float, alt: float = 15.0, seq: int = 0, **kw: object) -> MissionItem:
    lat, lon = GEO.to_latlon(e, n)
    return MissionItem(seq=seq, x=deg_to_e7(lat), y=deg_to_e7(lon), z=alt, param4=NAN, **kw)  # type: ignore[arg-type]


def renumber(items: list[MissionItem]) -> tuple[MissionItem, ...]:
    return tuple(it.with_seq(i) for i, it in enumerate(items))


def takeoff(alt: float = 15.0) -> MissionItem:
    return MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(GEO.lat_deg), y=deg_to_e7(GEO.lon_deg), z=alt)


def rtl() -> MissionItem:
    return MissionItem(seq=0, frame=MavFrame.MISSION, command=MavCmd.NAV_RETURN_TO_LAUNCH)


def home_item() -> MissionItem:
    return MissionItem(seq=0, frame=MavFrame.GLOBAL, x=deg_to_e7(GEO.lat_deg), y=deg_to_e7(GEO.lon_deg), z=GEO.alt_m)


def fly(nav: Navigator, max_s: float = 2000.0, dt: float = 0.05, until=None) -> list[int]:
    """Step until disarmed after the mission, or ``until(nav)``; return the reached seqs."""
    reached: list[int] = []
    for _ in range(int(max_s / dt)):
        nav.step(dt)
        reached += [e.seq for e in nav.events if isinstance(e, Reached)]
        nav.events.clear()
        if until is not None and until(nav):
            return reached
        if until is None and nav.finished and not nav.armed:
            return reached
    raise AssertionError(f"did not finish in {max_s} s; at {nav.current_seq}, reached {reached}")


def px4(items: list[MissionItem]) -> Navigator:
    nav = Navigator(flavour="px4", geo=GEO)
    nav.set_mission(renumber(items))
    return nav


def test_px4_mission_flies_every_item_and_lands_disarmed_at_home():
    nav = px4([takeoff(), at(40, 0), at(40, 40), at(0, 40), rtl()])
    assert nav.start_mission(NAN, NAN) == ACCEPTED
    assert nav.armed and nav.mode == "MISSION"
    reached = fly(nav)
    assert reached == [0, 1, 2, 3, 4]
    assert nav.landed and not nav.armed
    assert math.hypot(nav.body.e_m, nav.body.n_m) < 1.0
    assert nav.mission_state == 5  # COMPLETE


def test_waypoint_acceptance_radius_from_param2_and_hold_time_from_param1():
    nav = px4([takeoff(), at(100, 0, param1=20.0, param2=10.0), at(100, 50)])
    nav.start_mission(NAN, NAN)
    t_reach = None
    t_leave = None
    for _ in range(20000):
        nav.step(0.05)
        for e in nav.events:
            if isinstance(e, Reached) and e.seq == 1:
                t_reach = nav.sim_time_s
                dist = math.hypot(nav.body.e_m - 100.0, nav.body.n_m)
                assert 8.0 < dist <= 10.0  # reached at the 10 m radius, not at the point
        nav.events.clear()
        if t_reach is not None and nav.current_seq == 2:
            t_leave = nav.sim_time_s
            break
    assert t_reach is not None and t_leave is not None
    assert t_leave - t_reach == pytest.approx(20.0, abs=0.06)


def test_px4_without_takeoff_item_climbs_to_mis_takeoff_alt_first():
    nav = px4([at(30, 0, alt=25.0), MissionItem(seq=0, command=MavCmd.NAV_LAND)])
    nav.params.takeoff_alt_m = 12.0
    nav.start_mission(NAN, NAN)
    max_alt_before_moving = 0.0
    for _ in range(400):
        nav.step(0.05)
        if math.hypot(nav.body.e_m, nav.body.n_m) < 0.01:
            max_alt_before_moving = max(max_alt_before_moving, nav.body.u_m)
    assert max_alt_before_moving >= 11.4
    reached = fly(nav)
    assert reached == [0, 1]


def test_do_jump_repeats_counted_then_falls_through():
    jump = MissionItem(seq=0, frame=MavFrame.MISSION, command=MavCmd.DO_JUMP, param1=1, param2=2)
    nav = px4([takeoff(), at(20, 0), at(20, 20), jump, rtl()])
    nav.start_mission(NAN, NAN)
    reached = fly(nav)
    assert reached == [0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]


def test_ardupilot_jump_minus_one_repeats_forever():
    jump = MissionItem(seq=0, frame=MavFrame.MISSION, command=MavCmd.DO_JUMP, param1=2, param2=-1)
    nav = Navigator(flavour="ardupilot", geo=GEO)
    nav.set_mission(renumber([home_item(), takeoff(), at(20, 0), at(20, 20), jump, rtl()]))
    assert nav.start_mission(0, 0) == ACCEPTED
    assert nav.mode == "AUTO"
    assert nav.arm(True) == ACCEPTED
    reached = fly(nav, until=lambda n: n.reached.count(4) >= 6)
    assert reached[:4] == [1, 2, 3, 4]
    assert reached.count(2) >= 6 and 5 not in reached


def test_do_change_speed_in_a_mission_changes_cruise_speed():
    change = MissionItem(seq=0, frame=MavFrame.MISSION, command=MavCmd.DO_CHANGE_SPEED, param1=1, param2=3.0)
    nav = px4([takeoff(), change, at(300, 0), rtl()])
    nav.params.cruise_speed_m_s = 10.0
    nav.start_mission(NAN, NAN)
    top = 0.0
    fly(nav, until=lambda n: n.current_seq == 2 and n.body.e_m > 100)
    for _ in range(200):
        nav.step(0.05)
        top = max(top, nav.body.ground_speed_m_s)
    assert top == pytest.approx(3.0, abs=1e-6)


def test_ardupilot_auto_needs_a_takeoff_item_on_the_ground():
    nav = Navigator(flavour="ardupilot", geo=GEO)
    nav.set_mission(renumber([home_item(), at(20, 0), rtl()]))
    assert nav.arm(True) == ACCEPTED
    assert nav.set_mode("AUTO") == FAILED
    assert any("Missing Takeoff" in getattr(e, "text", "") for e in nav.events)
    assert nav.mode == "STABILIZE"


def test_land_item_lands_at_its_position_and_disarms():
    land = MissionItem(seq=0, command=MavCmd.NAV_LAND, x=at(30, 30).x, y=at(30, 30).y)
    nav = px4([takeoff(), land])
    nav.start_mission(NAN, NAN)
    assert fly(nav) == [0, 1]
    assert math.hypot(nav.body.e_m - 30, nav.body.n_m - 30) < 1.0 and not nav.armed


def test_px4_mission_end_in_the_air_switches_to_loiter():
    nav = px4([takeoff(), at(20, 0)])
    nav.start_mission(NAN, NAN)
    fly(nav, until=lambda n: n.finished)
    assert nav.mode == "LOITER" and nav.armed and not nav.landed


def test_ardupilot_mission_end_in_the_air_stays_in_auto():
    nav = Navigator(flavour="ardupilot", geo=GEO)
    nav.set_mission(renumber([home_item(), takeoff(), at(20, 0)]))
    nav.arm(True)
    nav.set_mode("AUTO")
    fly(nav, until=lambda n: n.finished)
    assert nav.mode == "AUTO" and nav.armed and nav.mission_state == 5


def test_rtl_mode_and_land_mode_disarm_on_touchdown():
    for mode in ("RTL", "LAND"):
        nav = px4([takeoff(), at(50, 0)])
        nav.arm(True)
        assert nav.takeoff(20.0) == ACCEPTED
        fly(nav, until=lambda n: n.mode == "LOITER")
        assert nav.body.u_m >= 19.5
        assert nav.set_mode(mode) == ACCEPTED
        fly(nav, until=lambda n: not n.armed)
        assert nav.landed


def test_disarm_in_the_air_is_denied_unless_forced():
    nav = px4([takeoff()])
    nav.arm(True)
    nav.takeoff(10.0)
    fly(nav, until=lambda n: n.body.u_m > 5)
    assert nav.arm(False) == DENIED and nav.armed
    assert nav.arm(False, force=True) == ACCEPTED and not nav.armed


def test_set_current_and_restart_after_completion():
    nav = px4([takeoff(), at(10, 0), at(20, 0)])
    assert nav.set_current(2)
    assert not nav.set_current(3)
    nav.start_mission(NAN, NAN)
    reached = fly(nav, until=lambda n: n.finished)
    assert reached == [2]


# ------------------------------------------------------------------ commands
def test_commands_dispatch_modes_and_nan_params():
    nav = px4([takeoff(), at(10, 0)])
    h = CommandHandler(nav)
    p = (NAN,) * 7
    assert h.handle(400, (1.0, *p[1:])).result == ACCEPTED and nav.armed
    assert h.handle(176, (1.0, 4.0, 4.0, *p[3:])).result == ACCEPTED and nav.mode == "MISSION"
    assert h.handle(176, (1.0, 4.0, 3.0, *p[3:])).result == ACCEPTED and nav.mode == "LOITER"
    assert h.handle(176, (0.0, 4.0, 4.0, *p[3:])).result == DENIED  # no CUSTOM_MODE_ENABLED
    assert h.handle(176, (1.0, 99.0, 0.0, *p[3:])).result == FAILED
    assert h.handle(178, p).result == ACCEPTED  # NaN speed: not set
    assert h.handle(178, (1.0, 4.0, *p[2:])).result == ACCEPTED and nav.speed_m_s == 4.0
    assert h.handle(31337, p).result == UNSUPPORTED
    assert h.handle(512, (148.0, *p[1:])).send == (148,)
    assert h.handle(512, (397.0, *p[1:])).result == UNSUPPORTED
    assert h.handle(511, (33.0, 100000.0, *p[2:])).interval == (33, 100000.0)
    assert h.set_mode_message(1, (4 << 16) | (4 << 24)) == ACCEPTED and nav.mode == "MISSION"


def test_ardupilot_mission_start_rejects_nonzero_items():
    nav = Navigator(flavour="ardupilot", geo=GEO)
    nav.set_mission(renumber([home_item(), takeoff(), at(20, 0)]))
    h = CommandHandler(nav)
    assert h.handle(300, (1.0, 2.0, *(NAN,) * 5)).result == DENIED
    assert h.handle(300, (0.0,) * 7).result == ACCEPTED and nav.mode == "AUTO"
    assert h.handle(176, (1.0, 4.0, *(NAN,) * 5)).result == ACCEPTED and nav.mode == "GUIDED"


def test_params_convert_ardupilot_centimetres_and_apply():
    nav = Navigator(flavour="ardupilot", geo=GEO)
    params = Params(nav)
    i = params.index_of("WPNAV_SPEED")
    assert i is not None
    assert params.get(i) == ("WPNAV_SPEED", pytest.approx(nav.params.cruise_speed_m_s * 100))
    assert params.set("WPNAV_SPEED", 750.0)
    assert nav.params.cruise_speed_m_s == pytest.approx(7.5)
    assert params.set("WPNAV_ACCEL", 400.0) and nav.limits.accel_m_s2 == pytest.approx(4.0)
    assert not params.set("NO_SUCH", 1.0)
    assert not params.set("WPNAV_SPEED", -5.0)
    assert Params(Navigator(flavour="px4", geo=GEO)).index_of("MPC_XY_CRUISE") is not None


def test_land_mode_descends_at_the_land_speed():
    nav = px4([takeoff()])
    nav.params.land_speed_m_s = 0.5
    nav.arm(True)
    nav.takeoff(10.0)
    fly(nav, until=lambda n: n.mode == "LOITER")
    nav.set_mode("LAND")
    fastest = 0.0
    for _ in range(2000):
        nav.step(0.05)
        fastest = min(fastest, nav.body.vu_m_s)
    assert fastest == pytest.approx(-0.5, abs=1e-9)


def test_reposition_holds_at_the_new_point_and_clearing_the_mission_holds():
    nav = px4([takeoff(), at(500, 0)])
    nav.start_mission(NAN, NAN)
    fly(nav, until=lambda n: n.current_seq == 1 and n.body.e_m > 50)
    nav.set_mission(())  # the mission is cleared while flying it
    assert nav.mode == "LOITER"
    lat, lon = GEO.to_latlon(-30.0, 40.0)
    assert CommandHandler(nav).handle(192, (-1.0, 1.0, 0.0, NAN, lat, lon, 25.0)).result == ACCEPTED
    fly(nav, max_s=200, until=lambda n: math.hypot(n.body.e_m + 30, n.body.n_m - 40) < 0.05)
    assert abs(nav.body.u_m - 25.0) < 0.05


def test_odd_missions_do_not_hang_land_on_the_ground_and_a_waypoint_at_0_m():
    nav = px4([MissionItem(seq=0, command=MavCmd.NAV_LAND, x=at(30, 0).x, y=at(30, 0).y)])
    nav.start_mission(NAN, NAN)
    assert fly(nav, max_s=10) == [0]
    nav = px4([takeoff(5.0), at(30, 0, alt=0.0), rtl()])
    nav.start_mission(NAN, NAN)
    assert fly(nav) == [0, 1, 2]
    nav = px4([rtl()])  # RTL as the only item, on the ground
    nav.start_mission(NAN, NAN)
    assert fly(nav, max_s=10) == [0]
