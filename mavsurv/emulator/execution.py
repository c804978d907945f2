"""Mission execution: what the current item asks of the vehicle, one simulated step at a time.

Pure functions over a :class:`~mavsurv.emulator.nav_state.MissionCursor` (the navigator) (split out
of it to keep one concept per module): DO items run at once (DO_JUMP with its
counters, DO_CHANGE_SPEED, camera and gimbal items through
:class:`~mavsurv.emulator.payload.Payload`, others as no-ops), NAV items yield a target until
they are reached, then hold for their hold time.
"""

from __future__ import annotations

import math

from mavsurv.emulator.nav_state import MissionCursor
from mavsurv.mission.items import MavCmd, MissionItem

#: Vertical acceptance (m) for waypoints, and for the RTL climb in the navigator.
ALT_ACCEPT_M = 1.0

_MAX_INSTANT_ITEMS = 64  # per step: guards against DO_JUMP loops without a NAV item
_NAV_COMMANDS = frozenset({16, 17, 18, 19, 20, 21, 22, 82, 93})


def mission_target(nav: MissionCursor) -> tuple[float, float, float] | None:
    """Where the mission wants the vehicle now; runs DO items on the way (at most a few per step)."""
    if nav.finished or not nav.items:
        return nav.hold_target()
    for _ in range(_MAX_INSTANT_ITEMS):
        if nav.finished:
            return nav.hold_target()
        if not 0 <= nav.current_seq < len(nav.items):
            nav.finish()
            return nav.hold_target()
        it = nav.items[nav.current_seq]
        if nav.flavour == "ardupilot" and nav.current_seq == 0:
            nav.advance()  # never fly the home slot
            continue
        if is_instant(it):
            _do_instant(nav, it)
            continue
        return _nav_target(nav, it)
    return nav.hold_target()


def is_instant(it: MissionItem) -> bool:
    """Whether an item completes at once (DO_*/CONDITION_* and anything that is not a NAV command)."""
    return it.command not in _NAV_COMMANDS


def _do_instant(nav: MissionCursor, it: MissionItem) -> None:
    seq = it.seq
    nav.mark_reached(seq)
    if it.command == MavCmd.DO_JUMP:
        target = int(it.param1) if math.isfinite(it.param1) else -1
        repeats = int(it.param2) if math.isfinite(it.param2) else 0
        done = nav.jumps.get(seq, 0)
        if not 0 <= target < len(nav.items):
            nav.note(f"DO_JUMP {seq}: target {target} does not exist", 4)
            nav.advance()
        elif repeats < 0 or done < repeats:
            nav.jumps[seq] = done + 1
            nav.advance(to=target)
        else:
            nav.advance()
        return
    if it.command == MavCmd.DO_CHANGE_SPEED:
        nav.change_speed(it.param2)
    if it.command == MavCmd.DO_FENCE_ENABLE and nav.flavour == "ardupilot":  # p1 1 on, 0 off (AP_Mission)
        nav.geofence.set_param("FENCE_ENABLE", 1.0 if it.param1 == 1 else 0.0)
    roi = nav.pos_of(it) if it.command == MavCmd.DO_SET_ROI_LOCATION else None
    if nav.payload.run(it, roi, (nav.body.e_m, nav.body.n_m, nav.body.u_m)):
        nav.events.extend(nav.payload.events)  # photos taken: CAMERA_IMAGE_CAPTURED for the socket layer
        nav.payload.events.clear()
    nav.advance()


def _nav_target(nav: MissionCursor, it: MissionItem) -> tuple[float, float, float] | None:
    leg = nav.leg
    cmd = it.command
    on_ground_ok = (MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND, MavCmd.NAV_RETURN_TO_LAUNCH)
    if leg.phase == "start" and nav.landed and cmd not in on_ground_ok:
        if nav.flavour == "ardupilot":
            return None  # ArduCopter does not take off without a takeoff item
        leg.phase = "implicit_takeoff"
    if leg.phase == "implicit_takeoff":
        if nav.body.u_m < nav.params.takeoff_alt_m - 0.5:
            return (nav.body.e_m, nav.body.n_m, nav.params.takeoff_alt_m)
        leg.phase = "start"
    if cmd == MavCmd.NAV_TAKEOFF:
        alt = nav.alt_of(it)
        if nav.body.u_m >= alt - 0.5:
            nav.mark_reached(it.seq)
            nav.advance()
            return (nav.body.e_m, nav.body.n_m, alt)
        return (nav.body.e_m, nav.body.n_m, alt)
    if cmd == MavCmd.NAV_RETURN_TO_LAUNCH:
        return nav.rtl_target()
    if cmd == MavCmd.NAV_LAND:
        if leg.phase == "start" and nav.landed:
            nav.touchdown()  # already on the ground: the landing is done
            return None
        if leg.phase == "start":
            pos = nav.pos_of(it)
            leg.target = (pos[0], pos[1], nav.body.u_m)
            leg.phase = "approach"
        if leg.phase == "approach":
            assert leg.target is not None
            if nav.body.horizontal_distance_m(leg.target[0], leg.target[1]) > 0.5:
                return leg.target
            leg.phase = "descend"
        if nav.landed:
            nav.touchdown()
            return None
        assert leg.target is not None
        return (leg.target[0], leg.target[1], -1.0)
    if cmd == MavCmd.NAV_DELAY:
        if leg.phase == "start":
            leg.phase = "hold"
            leg.target = (nav.body.e_m, nav.body.n_m, nav.body.u_m)
            leg.hold_until_s = nav.sim_time_s + (it.param1 if math.isfinite(it.param1) and it.param1 > 0 else 0.0)
        if nav.sim_time_s >= leg.hold_until_s:
            nav.mark_reached(it.seq)
            nav.advance()
        return leg.target
    # Waypoint-like: fly there, report, hold, move on.
    if leg.phase == "start":
        leg.target = nav.pos_of(it)
        leg.phase = "fly"
    assert leg.target is not None
    if leg.phase == "fly":
        radius = it.param2 if cmd == MavCmd.NAV_WAYPOINT and math.isfinite(it.param2) and it.param2 > 0 else 0.0
        radius = radius or nav.params.acceptance_radius_m
        if (
            nav.body.horizontal_distance_m(leg.target[0], leg.target[1]) <= radius
            and abs(nav.body.u_m - leg.target[2]) <= ALT_ACCEPT_M
        ):
            nav.mark_reached(it.seq)
            leg.phase = "hold"
            leg.hold_until_s = nav.sim_time_s + _hold_time_s(nav, it)
    if leg.phase == "hold" and nav.sim_time_s >= leg.hold_until_s:
        nav.advance()
    return leg.target


def _hold_time_s(nav: MissionCursor, it: MissionItem) -> float:
    p1 = it.param1 if math.isfinite(it.param1) else 0.0
    if it.command in (MavCmd.NAV_WAYPOINT, 82, MavCmd.NAV_LOITER_TIME):
        return max(0.0, p1)
    if it.command == MavCmd.NAV_LOITER_TURNS:
        radius = abs(it.param3) if math.isfinite(it.param3) and it.param3 else 10.0
        speed = nav.speed_m_s or nav.params.cruise_speed_m_s
        return max(0.0, p1) * 2 * math.pi * radius / max(speed, 0.1)
    if it.command == MavCmd.NAV_LOITER_UNLIM:
        return math.inf
    return 0.0
