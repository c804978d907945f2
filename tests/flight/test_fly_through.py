"""The emulator flies through waypoints with a known next leg, slowing only for the turn, and stops at holds.

A mission with known turn angles is flown on the emulator over MAVLink (``mavsurv.flight.fly``): take-off,
A (straight on to B), B (a 90 degree turn towards C), C (a 3 s hold), D, return to launch.  The ground
speed along the flown track, from consecutive GLOBAL_POSITION_INT samples, shows where it slowed.
"""

from __future__ import annotations

import math

import pytest

from mavsurv.emulator.dynamics import Geo, Limits
from mavsurv.emulator.execution import corner_speed_m_s
from mavsurv.emulator.nav_state import FlightParams
from mavsurv.flight.fly import fly
from mavsurv.mission.items import MavCmd, MavFrame, Mission, MissionItem, deg_to_e7

HOME = (47.397742, 8.545594, 488.0)
GEO = Geo(lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2])
CRUISE_M_S, ALT_M, RADIUS_M = 8.0, 20.0, 3.0
#: (east, north) m of A, B, C, D and their hold times: straight on at A, 90 degrees at B, a hold at C.
POINTS = {"A": ((0.0, 100.0), 0.0), "B": ((0.0, 200.0), 0.0), "C": ((100.0, 200.0), 3.0), "D": ((200.0, 200.0), 0.0)}


def _mission(autopilot: str) -> Mission:
    items: list[MissionItem] = []

    def add(**kw: object) -> None:
        items.append(MissionItem(seq=len(items), **kw))  # type: ignore[arg-type]

    if autopilot == "ardupilot":
        add(frame=MavFrame.GLOBAL, x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=HOME[2])
    add(command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=ALT_M, param4=math.nan)
    add(command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, param1=1.0, param2=CRUISE_M_S, param3=-1.0)
    for (e, n), hold_s in POINTS.values():
        lat, lon = GEO.to_latlon(e, n)
        add(x=deg_to_e7(lat), y=deg_to_e7(lon), z=ALT_M, param1=hold_s, param2=RADIUS_M, param4=math.nan)
    add(command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION)
    return Mission(items=tuple(items), home_lat_deg=HOME[0], home_lon_deg=HOME[1], home_alt_m=HOME[2],
                   autopilot=autopilot)  # type: ignore[arg-type]


def _min_speed_near(track, e0: float, n0: float, within_m: float) -> float:
    """Smallest ground speed between consecutive samples whose midpoint lies within ``within_m`` of (e0, n0)."""
    pts = [(t, *GEO.to_enu(lat, lon)) for t, lat, lon, _alt in track]
    speeds = [math.hypot(e1 - e, n1 - n) / (t1 - t) for (t, e, n), (t1, e1, n1) in zip(pts, pts[1:], strict=False)
              if t1 > t and math.hypot((e + e1) / 2 - e0, (n + n1) / 2 - n0) <= within_m]
    assert len(speeds) >= 3, "too few samples near the waypoint"
    return min(speeds)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_flies_through_straight_and_turn_waypoints_and_stops_at_the_hold(autopilot: str) -> None:
    rep = fly(_mission(autopilot), speedup=50.0, max_sim_s=600.0)
    assert rep.landed
    first = 1 if autopilot == "ardupilot" else 0
    assert set(range(first, first + 7)) <= set(rep.reached_seqs)  # takeoff, speed, A, B, C, D, RTL
    # ArduCopter stores no param2 and switches at WPNAV_RADIUS (the emulator's default parameter)
    radius = RADIUS_M if autopilot == "px4" else FlightParams().acceptance_radius_m
    (a, _), (b, _), (c, _), _d = POINTS.values()
    # Straight on at A: no slowing at all.
    assert _min_speed_near(rep.track, *a, within_m=12.0) >= 0.98 * CRUISE_M_S
    # 90 degrees at B: slowed to about the model's corner speed, not stopped.
    corner = corner_speed_m_s(autopilot, (0.0, 200.0 - radius, ALT_M), (*b, ALT_M), (*c, ALT_M), radius_m=radius,
                              cruise_m_s=CRUISE_M_S, accel_m_s2=Limits().accel_m_s2)
    assert corner < 0.7 * CRUISE_M_S
    at_b = _min_speed_near(rep.track, *b, within_m=12.0)
    assert 0.5 * corner <= at_b <= corner + 0.3
    # The 3 s hold at C: a stop.
    assert _min_speed_near(rep.track, *c, within_m=5.0) < 0.2


def test_corner_speed_falls_with_the_turn_angle() -> None:
    """Straight on keeps cruise, sharper turns are slower; a reversal: ArduCopter stops, PX4 plans 0 at the
    waypoint, so it crosses the circle at most at sqrt(2 a R) and stops on the waypoint (both keep the hull)."""
    a, r = Limits().accel_m_s2, 3.0
    for flavour in ("px4", "ardupilot"):
        speeds = []
        for turn_deg in (0, 30, 60, 90, 135, 180):
            t = math.radians(turn_deg)
            nxt = (50.0 * math.sin(t), 50.0 * math.cos(t), 20.0)
            speeds.append(corner_speed_m_s(flavour, (0.0, -50.0, 20.0), (0.0, 0.0, 20.0), nxt, radius_m=r,
                                           cruise_m_s=12.0, accel_m_s2=a))
        assert speeds[0] == 12.0, flavour
        assert all(x >= y for x, y in zip(speeds, speeds[1:], strict=False)), (flavour, speeds)
        assert speeds[1] < 12.0 and speeds[3] <= math.sqrt(2 * a * r) + 1e-9, (flavour, speeds)
        assert speeds[-1] == (0.0 if flavour == "ardupilot" else pytest.approx(math.sqrt(2 * a * r))), flavour
    # the next waypoint within the radius: stop (PX4 "waypoint_overlap")
    assert corner_speed_m_s("px4", (0.0, -50.0, 20.0), (0.0, 0.0, 20.0), (0.0, 2.0, 20.0), radius_m=3.0,
                            cruise_m_s=12.0, accel_m_s2=a) == 0.0
