"""A mission replaced in flight keeps flying (PX4 and ArduPilot source: mavsurv/emulator/mission_replace.py)."""

from __future__ import annotations

import math
from dataclasses import replace

from mavsurv.emulator.dynamics import Geo
from mavsurv.emulator.nav_state import Reached
from mavsurv.emulator.navigator import Navigator
from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, deg_to_e7

GEO = Geo(lat_deg=47.397742, lon_deg=8.545594, alt_m=488.0)


def _at(e: float, n: float) -> MissionItem:
    lat, lon = GEO.to_latlon(e, n)
    return MissionItem(seq=0, x=deg_to_e7(lat), y=deg_to_e7(lon), z=15.0, param4=math.nan)


def _mission(flavour: str, points: list[tuple[float, float]]) -> tuple[MissionItem, ...]:
    items = [MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(GEO.lat_deg), y=deg_to_e7(GEO.lon_deg),
                         z=15.0)]
    if flavour == "ardupilot":
        items.insert(0, MissionItem(seq=0, frame=MavFrame.GLOBAL, x=items[0].x, y=items[0].y, z=GEO.alt_m))
    items += [_at(e, n) for e, n in points]
    return tuple(it.with_seq(i) for i, it in enumerate(items))


def _fly_to(nav: Navigator, seq: int) -> None:
    for _ in range(40000):
        nav.step(0.05)
        if any(isinstance(e, Reached) and e.seq == seq for e in nav.events):
            nav.events.clear()
            return
        nav.events.clear()
    raise AssertionError(f"item {seq} not reached; at {nav.current_seq}")


def _flying(flavour: str) -> Navigator:
    nav = Navigator(flavour=flavour, geo=GEO)
    nav.set_mission(_mission(flavour, [(40.0 * i, 0.0) for i in range(1, 7)]))
    if flavour == "ardupilot":
        nav.arm(True)
        nav.set_mode("AUTO")
    else:
        nav.start_mission(math.nan, math.nan)
    first = 2 if flavour == "ardupilot" else 1
    _fly_to(nav, first + 2)  # three waypoints flown: current is the next one
    assert nav.armed and not nav.landed
    return nav


def test_px4_and_ardupilot_keep_the_index_when_the_mission_is_replaced_in_flight() -> None:
    for flavour in ("px4", "ardupilot"):
        nav = _flying(flavour)
        before = nav.current_seq
        new = _mission(flavour, [(40.0 * i, 20.0) for i in range(1, 9)])
        nav.set_mission(new)
        assert nav.current_seq == before, flavour  # not item 0 / 1: it flies on
        assert nav.armed and not nav.landed and nav.behaviour.name == "MISSION"
        _fly_to(nav, before)  # the new item at that index
        assert abs(nav.body.n_m - 20.0) < 3.0


def test_px4_takes_the_item_flagged_current_in_the_upload() -> None:
    nav = _flying("px4")
    new = list(_mission("px4", [(40.0 * i, 20.0) for i in range(1, 9)]))
    new[6] = replace(new[6], current=1)
    nav.set_mission(tuple(new))
    assert nav.current_seq == 6


def test_a_shorter_mission_in_flight_continues_at_its_last_item_and_on_the_ground_starts_over() -> None:
    nav = _flying("px4")
    nav.set_mission(_mission("px4", [(10.0, 10.0)]))
    assert nav.current_seq == 1  # constrained to the new mission (mission_base.cpp updateMavlinkMission)
    ground = Navigator(flavour="px4", geo=GEO)
    ground.set_mission(_mission("px4", [(40.0, 0.0), (80.0, 0.0)]))
    ground.set_current(2)
    ground.set_mission(_mission("px4", [(40.0, 0.0), (80.0, 0.0)]))
    assert ground.current_seq == 0
