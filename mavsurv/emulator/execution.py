"""Mission execution: what the current item asks of the vehicle, one simulated step at a time.

Pure functions over a :class:`~mavsurv.emulator.nav_state.MissionCursor` (the navigator) (split out
of it to keep one concept per module): DO items run at once (DO_JUMP with its
counters, DO_CHANGE_SPEED, camera and gimbal items through
:class:`~mavsurv.emulator.payload.Payload`, others as no-ops), NAV items yield a target until
they are reached, then hold for their hold time.

A NAV_WAYPOINT without hold time whose next NAV item has a position is *flown through*, as
both autopilots do: the vehicle slows only to the corner speed of :func:`corner_speed_m_s`
at the waypoint and turns onto the next leg as soon as it is inside the acceptance radius
(docs/emulator.md "Flying through waypoints" gives the model and how it simplifies them).
"""

from __future__ import annotations

import math

from mavsurv.emulator.nav_state import MissionCursor
from mavsurv.mission.items import MavCmd, MissionItem

#: Vertical acceptance (m) for waypoints, and for the RTL climb in the navigator.
ALT_ACCEPT_M = 1.0

_MAX_INSTANT_ITEMS = 64  # per step: guards against DO_JUMP loops without a NAV item
_NAV_COMMANDS = frozenset({16, 17, 18, 19, 20, 21, 22, 82, 93})
#: NAV commands whose position a fly-through waypoint turns towards: WAYPOINT, LOITER_UNLIM,
#: LOITER_TURNS, LOITER_TIME, LAND, SPLINE_WAYPOINT, with lat/lon set (ArduCopter/mode_auto.cpp
#: ``ModeAuto::do_nav_wp``: "if next command's lat, lon is specified then do not slowdown";
#: PX4 FlightTaskAuto.cpp ``update`` plans with the triplet's next waypoint).
_NEXT_LEG_COMMANDS = frozenset({16, 17, 18, 19, 21, 82})
#: PX4 MPC_XY_TRAJ_P default (mc_pos_control_params.c): the share of MPC_ACC_HOR a corner may use
#: (PositionSmoothing.cpp ``_getMaxXYSpeed`` passes it as ``max_acc_xy_radius_scale``).
PX4_XY_TRAJ_P = 0.5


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
        seq = nav.current_seq
        target = _nav_target(nav, it)
        if it.command == MavCmd.NAV_WAYPOINT and (nav.current_seq != seq or nav.finished):
            continue  # passed (or its hold ended): head for the next item in this very step
        return target
    return nav.hold_target()


def corner_speed_m_s(
    flavour: str,
    here: tuple[float, float, float],
    wp: tuple[float, float, float],
    nxt: tuple[float, float, float],
    *,
    radius_m: float,
    cruise_m_s: float,
    accel_m_s2: float,
) -> float:
    """Horizontal speed at which the vehicle may cross the acceptance circle (radius ``R``) of a
    fly-through waypoint ``wp`` between ``here`` and ``nxt`` (ENU m), where it turns onto the next leg.

    ``theta`` is the change of heading at ``wp`` (0 = straight on), ``a`` the acceleration limit.

    PX4 (``math::trajectory::computeStartXYSpeedFromWaypoints``, src/lib/motion_planning/
    TrajectoryConstraints.hpp @ 0e61b5ce; ``computeMaxSpeedInWaypoint`` and
    ``computeMaxSpeedFromDistance``, src/lib/mathlib/math/TrajMath.hpp @ 0c480272): the speed AT
    ``wp`` is ``v_wp = min(cruise, sqrt(MPC_XY_TRAJ_P * a * R * tan(alpha / 2)), v_exit)``, with
    ``alpha = 180 deg - theta`` and ``v_exit`` the speed that still stops at ``nxt`` (PX4 looks one
    waypoint ahead); 0 when ``nxt`` lies within ``R`` ("waypoint_overlap").  Before ``wp`` the
    limit is ``computeMaxSpeedFromDistance(d, v_wp)``; the point mass has no jerk limit, so that is
    ``sqrt(v_wp^2 + 2 a d)`` and ``v_exit = sqrt(2 a d_next)``; at the circle ``d = R``.

    ArduCopter (``SCurve::advance_target_along_track``, libraries/AP_Math/SCurve.cpp @ 025583c9,
    called by ``AC_WPNav::advance_wp_target_along_track`` with WPNAV_RADIUS): the next leg's
    acceleration overlaps this leg's deceleration, so the speed at the turn's mid point is
    ``v_s cos(theta / 2)``, ``v_s`` the leg speed when the blend starts; the blend starts only when
    that mid point lies within the radius, ``v_s^2 sin(theta / 2) / (4 a)`` from ``wp`` with a
    constant acceleration, so ``v_s <= sqrt(4 a R / sin(theta / 2))``; a next leg of length ``d``
    from rest to rest peaks at ``sqrt(a d)``; a full reversal stops.  The corner acceleration check
    (``2 a sin(theta / 2)`` against WPNAV_ACCEL_C, by default 2 WPNAV_ACCEL) never bites below 180 deg.
    The emulator crosses the circle at ``v_s``; its per-axis acceleration toward the next leg then
    overlaps the two profiles, about ``v_s cos(theta / 2)`` mid-turn.

    Both are then capped by the emulator's own margin rule (not an autopilot's): the velocity across
    the next leg, ``v sin(theta)``, must die out before the vehicle crosses that leg's line, which
    is ``R sin(theta)`` away (``R`` for turns of 90 deg or more), so the turn stays in the
    acceptance disc's hull with the next waypoint that :mod:`mavsurv.mission.margins` keeps clear:
    ``v <= sqrt(2 a R / sin(theta))``, ``sqrt(2 a R)`` from 90 deg on.
    """
    ie, in_ = wp[0] - here[0], wp[1] - here[1]
    oe, on = nxt[0] - wp[0], nxt[1] - wp[1]
    d_in, d_next = math.hypot(ie, in_), math.hypot(oe, on)
    if d_next <= max(radius_m, 1e-3):
        return 0.0  # the next waypoint lies within the radius: stop (PX4 "waypoint_overlap")
    # cosine of the change of heading (1 = straight on); no incoming direction: take it as straight
    cos_turn = (ie * oe + in_ * on) / (d_in * d_next) if d_in > 1e-6 else 1.0
    turn = math.acos(max(-1.0, min(1.0, cos_turn)))
    a, r = accel_m_s2, radius_m
    if flavour == "px4":
        alpha = min(math.pi - turn, math.pi - 1e-6)  # PX4's safe_alpha
        v_wp = min(cruise_m_s, math.sqrt(PX4_XY_TRAJ_P * a * r * math.tan(alpha / 2.0)), math.sqrt(2.0 * a * d_next))
        v = math.sqrt(v_wp * v_wp + 2.0 * a * r)
    else:
        half = turn / 2.0
        if math.cos(half) < 1e-6:
            return 0.0  # a full reversal: the blend's mid point speed is 0
        v = math.sqrt(a * d_next)
        if math.sin(half) > 1e-9:
            v = min(v, math.sqrt(4.0 * a * r / math.sin(half)))
    across = math.sin(turn) if turn < math.pi / 2 else 1.0
    if across > 1e-9:
        v = min(v, math.sqrt(2.0 * a * r / across))
    return min(v, cruise_m_s)


def next_position(nav: MissionCursor) -> tuple[float, float, float] | None:
    """Position of the NAV item after the current one (DO items skipped, DO_JUMPs followed as they
    would be taken), or None when it has none (RTL, takeoff, 0/0 "here", the end of the mission).
    """
    seq = nav.current_seq + 1
    jumps = dict(nav.jumps)
    for _ in range(_MAX_INSTANT_ITEMS):
        if not 0 <= seq < len(nav.items):
            return None
        it = nav.items[seq]
        if it.command == MavCmd.DO_JUMP:
            target = int(it.param1) if math.isfinite(it.param1) else -1
            repeats = int(it.param2) if math.isfinite(it.param2) else 0
            done = jumps.get(seq, 0)
            if not 0 <= target < len(nav.items):
                return None
            if repeats < 0 or done < repeats:
                jumps[seq] = done + 1
                seq = target
            else:
                seq += 1
            continue
        if is_instant(it):
            seq += 1
            continue
        if it.command in _NEXT_LEG_COMMANDS and not (it.x == 0 and it.y == 0):
            return nav.pos_of(it)
        return None
    return None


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
    # Waypoint-like: fly there (or through), report, hold, move on.
    if leg.phase == "start":
        leg.target = nav.pos_of(it)
        leg.phase = "fly"
        if cmd == MavCmd.NAV_WAYPOINT and _hold_time_s(nav, it) == 0:
            leg.next_pos = next_position(nav)  # PX4 "hold 0 flies through"; ArduCopter do_nav_wp "fast"
    assert leg.target is not None
    if leg.phase == "fly":
        # PX4 mission_block.cpp is_mission_item_reached_or_completed @ 0033384b: a multicopter takes
        # the item's acceptance radius (param2) when set, else NAV_ACC_RAD.  ArduCopter stores no
        # param2 (facts 1.6a): it comes back 0 and WPNAV_RADIUS applies.
        radius = it.param2 if cmd == MavCmd.NAV_WAYPOINT and math.isfinite(it.param2) and it.param2 > 0 else 0.0
        radius = radius or nav.params.acceptance_radius_m
        leg.pass_m_s = leg.pass_at_m = 0.0
        if leg.next_pos is not None and abs(nav.body.u_m - leg.target[2]) <= ALT_ACCEPT_M:
            cruise = min(nav.speed_m_s or nav.params.cruise_speed_m_s, nav.limits.max_speed_m_s)
            here = (nav.body.e_m, nav.body.n_m, nav.body.u_m)
            leg.pass_m_s = corner_speed_m_s(nav.flavour, here, leg.target, leg.next_pos, radius_m=radius,
                                            cruise_m_s=cruise, accel_m_s2=nav.limits.accel_m_s2)
            leg.pass_at_m = radius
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
