"""Missions of a fleet plan's sorties (issue 19 item 2): take-off at base on the vehicle's layer, join, laps, leave, land."""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fleet_hand import hand_plan

from mavsurv.errors import InputError
from mavsurv.mission.builder import MissionOptions
from mavsurv.mission.fleet_missions import first_sorties, fleet_missions, sortie_mission, sortie_names
from mavsurv.mission.items import MavCmd
from mavsurv.mission.preflight import mission_time_s


@pytest.fixture(scope="module")
def planned():
    return hand_plan()


def _near(it, lat, lon):
    return abs(it.lat_deg - lat) < 1e-6 and abs(it.lon_deg - lon) < 1e-6


def test_names_say_slot_and_relief_role(planned):
    _, plan = planned
    assert sortie_names(plan) == ["yard-d1", "yard-d2", "yard-s1-d1"]
    assert first_sorties(plan) == {1: 0, 2: 1, 3: 2}


def test_each_sortie_takes_off_at_base_on_its_layer_and_lands_there(planned):
    smap, plan = planned
    lat, lon = smap.grid.cell_to_latlon(plan.base)
    alts = []
    for sm in fleet_missions(plan, smap):
        items = sm.mission.items
        assert items[0].command == MavCmd.NAV_TAKEOFF and _near(items[0], lat, lon)
        assert items[-1].command == MavCmd.NAV_LAND and _near(items[-1], lat, lon)
        flown = {it.z for it in items if it.command == MavCmd.NAV_WAYPOINT}
        assert flown == {items[0].z} == {smap.altitude_m + (sm.sortie.sysid - 1) * plan.spec.layer_m}
        alts.append(items[0].z)
        assert (sm.mission.home_lat_deg, sm.mission.home_lon_deg) == (lat, lon)
    assert alts == [20.0, 25.0, 30.0]


def test_laps_are_one_do_jump_to_the_loop_and_the_time_fits_the_schedule(planned):
    smap, plan = planned
    for sm in fleet_missions(plan, smap):
        jumps = [it for it in sm.mission.items if it.command == MavCmd.DO_JUMP]
        assert sm.laps == (3 if sm.sortie.role == "primary" else 2)
        assert [it.param2 for it in jumps] == [sm.laps - 1]
        # the jump goes back to the loop's first group, right after the join waypoint
        target = sm.mission.items[int(jumps[0].param1)]
        assert target.seq == jumps[0].param1
        # the pre-flight estimator (climb, legs, holds, repeats, descent) lands when the schedule says
        assert mission_time_s(sm.mission) == pytest.approx(sm.sortie.duration_s, abs=1.0)


def test_the_join_waypoint_holds_for_the_schedule_slack(planned):
    smap, plan = planned
    join = smap.grid.cell_to_latlon(plan.drones[0].loop[0])  # gate, a target: 5 s hold
    sm = fleet_missions(plan, smap)[0]
    assert sm.wait_s == pytest.approx(10.0)
    waypoints = [it for it in sm.mission.items if it.command == MavCmd.NAV_WAYPOINT and _near(it, *join)]
    assert [it.param1 for it in waypoints] == pytest.approx([15.0] + [5.0] * (len(waypoints) - 1))


def test_roi_at_every_target_passed_and_none_with_camera_none(planned):
    smap, plan = planned
    sm = fleet_missions(plan, smap)[1]  # slot 2: silo and tank
    items = sm.mission.items
    rois = [i for i, it in enumerate(items) if it.command == MavCmd.DO_SET_ROI_LOCATION]
    assert rois and all(items[i + 1].command == MavCmd.NAV_WAYPOINT and items[i + 1].param1 >= 5.0 for i in rois)
    at = {(round(items[i].lat_deg, 6), round(items[i].lon_deg, 6)) for i in rois}
    cells = {c: tuple(round(v, 6) for v in smap.grid.cell_to_latlon(c)) for c in smap.target_cells}
    # its own targets, and any other target the take-off leg passes (a pass is a pass: gate at [2,2])
    assert {cells[(7, 2)], cells[(7, 7)]} <= at <= set(cells.values())
    bare = sortie_mission(plan, smap, plan.sorties[1], options=MissionOptions(camera="none"))
    assert not [it for it in bare.items if it.command == MavCmd.DO_SET_ROI_LOCATION]
    photo = sortie_mission(plan, smap, plan.sorties[1], options=MissionOptions(camera="photo"))
    assert len([it for it in photo.items if it.command == MavCmd.IMAGE_START_CAPTURE]) == len(rois)


def test_ardupilot_numbering_has_the_home_slot_and_shifted_jump(planned):
    smap, plan = planned
    px4 = sortie_mission(plan, smap, plan.sorties[0])
    ap = sortie_mission(plan, smap, plan.sorties[0], options=MissionOptions(autopilot="ardupilot"))
    assert len(ap.items) == len(px4.items) + 1 and ap.autopilot == "ardupilot"
    jp = next(it for it in px4.items if it.command == MavCmd.DO_JUMP)
    ja = next(it for it in ap.items if it.command == MavCmd.DO_JUMP)
    assert ja.param1 == jp.param1 + 1


def test_a_layer_above_the_ceiling_is_refused_naming_the_vehicle():
    smap, plan = hand_plan(layer_m=50.0)  # sysid 3 at 20 + 2 * 50 = 120 m: allowed; 55 m gives 130 m
    fleet_missions(plan, smap)
    smap, plan = hand_plan(layer_m=55.0)
    with pytest.raises(InputError, match=r"yard-s1-d1 \(sortie of sysid 3 on slot 1.*altitude"):
        fleet_missions(plan, smap)


def test_times_that_do_not_fit_the_loop_are_refused(planned):
    smap, plan = planned
    s = plan.sorties[0]
    more = 0.4 * plan.drones[0].loop_time_s
    odd = replace(s, leave_s=s.leave_s + more, land_s=s.land_s + more)
    bad = replace(plan, sorties=(odd, *plan.sorties[1:]))
    with pytest.raises(InputError, match=r"sortie of sysid 1 on slot 1.*no whole number of laps"):
        sortie_mission(bad, smap, odd)
    far = replace(s, join_index=99, leave_index=99)
    bad = replace(plan, sorties=(far, *plan.sorties[1:]))
    with pytest.raises(InputError, match="join_index 99 is not on the slot's loop"):
        sortie_mission(bad, smap, far)
    with pytest.raises(InputError, match="not in the fleet plan"):
        sortie_mission(plan, smap, far)


def test_a_mission_beyond_the_endurance_is_refused(planned):
    smap, plan = planned
    # a schedule that forgets the climb and descent: its sortie fits the endurance, the flown mission does not
    s = plan.sorties[1]
    tight = replace(plan, spec=replace(plan.spec, endurance_s=math.ceil(s.duration_s)))
    tight = replace(tight, sorties=tuple(replace(x, land_s=min(x.land_s, x.takeoff_s + tight.spec.endurance_s))
                                         for x in plan.sorties))
    last = replace(tight.sorties[1], land_s=tight.sorties[1].land_s - 25.0)
    tight = replace(tight, sorties=(tight.sorties[0], last, tight.sorties[2]),
                    spec=replace(tight.spec, endurance_s=last.duration_s))
    with pytest.raises(InputError, match=r"yard-d2 .*mission time: about .* s with the climb to 25 m and the descent, "
                                         r"more than the fleet's endurance_s"):
        sortie_mission(tight, smap, last)
