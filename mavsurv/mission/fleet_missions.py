"""A fleet plan's sorties as missions: one per vehicle and relief role (issue 19, item 2).

:func:`sortie_mission` turns one :class:`~mavsurv.planning.fleet.records.Sortie` into the
mission its vehicle flies on one battery, built by the single-drone builder
(:func:`mavsurv.mission.builder.build_mission`) so that payload items, fence, acceptance
radii and the no-fly margin checks are exactly a single mission's:

1. NAV_TAKEOFF at the vehicle's own pad (``plan.pad_of(sysid)``, :mod:`mavsurv.planning.fleet.pads`;
   the fleet's ``base`` in a plan without pads) to the vehicle's own altitude layer
   (:meth:`FleetSpec.altitude_m`: ``altitude_m + (sysid - 1) * layer_m``);
2. the fastest legal path (holds at target cells counted) from the pad to the loop's cell ``join_index``; that
   waypoint holds for the time the schedule leaves before the join (the vehicle waits on
   its layer, so it joins at ``join_s`` and not before);
3. the loop, starting and ending at ``join_index``, flown ``laps`` times (one DO_JUMP
   repeating it ``laps - 1`` more times); then the part of the loop from ``join_index`` on
   to ``leave_index``;
4. the fastest legal path back to the pad and NAV_LAND there.

``laps`` is what makes ``leave_s - join_s`` come out: whole laps of ``loop_time_s`` plus the
arc from ``join_index`` to ``leave_index`` (same clock as the planner: ``speed_m_s``,
``hold_s`` at every target cell passed, :func:`mavsurv.planning.patrol.loop.evaluate_loop`).
A sortie whose times do not fit its loop, that flies no part of it, or whose mission breaks
a pre-flight limit (altitude above 120 m, a mission time beyond the endurance, ...) is refused
with one :class:`~mavsurv.errors.InputError` naming the vehicle and the slot.

File names (:func:`sortie_names`): ``NAME-d<slot>`` is the slot's own vehicle (sysid ==
slot) flying it; ``NAME-s<j>-d<slot>`` spare ``j`` (sysid ``drones + j``) relieving it;
``NAME-v<sysid>-d<slot>`` a slot vehicle flying another slot; a second sortie of the same
vehicle on the same slot in one period gets ``-2`` (then ``-3``, ...), in take-off order.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from mavsurv.errors import InputError
from mavsurv.mission.builder import MissionOptions, build_mission, convert_autopilot
from mavsurv.mission.items import MavCmd, Mission
from mavsurv.mission.preflight import Limits, VehicleFacts, check_mission, errors, mission_time_s
from mavsurv.planning.patrol.graph import MoveGraph, move_length_m
from mavsurv.planning.route import Route
from mavsurv.survey.fleet_spec import CLIMB_M_S
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap

if TYPE_CHECKING:
    from mavsurv.planning.fleet.records import DroneLoop, FleetPlan, Sortie

#: Waits shorter than this are not written as a hold.
MIN_WAIT_S = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class SortieMission:
    """One sortie's mission and what the files and the schedule say about it.

    Attributes:
        name: the file stem (``NAME-d1``, ``NAME-s1-d2``, ...; see the module text).
        sortie: the schedule's sortie.
        mission: the mission in the options' numbering.
        laps: whole loops flown between join and leave.
        wait_s: the hold at the join point (the schedule's slack before ``join_s``).
        altitude_m: the vehicle's flight altitude (its layer).
    """

    name: str
    sortie: Sortie
    mission: Mission
    laps: int
    wait_s: float
    altitude_m: float


def _who(plan: FleetPlan, s: Sortie) -> str:
    return f"sortie of sysid {s.sysid} on slot {s.slot} (take-off {s.takeoff_s:g} s)"


def sortie_names(plan: FleetPlan) -> list[str]:
    """The file stem of each of ``plan.sorties``, in their order (see the module text)."""
    n = plan.spec.drones
    order = sorted(range(len(plan.sorties)), key=lambda i: (plan.sorties[i].takeoff_s, i))
    seen: dict[tuple[int, int], int] = {}
    names = [""] * len(plan.sorties)
    for i in order:
        s = plan.sorties[i]
        if s.sysid > n:
            who = f"s{s.sysid - n}-"
        elif s.sysid != s.slot:
            who = f"v{s.sysid}-"
        else:
            who = ""
        k = seen[(s.sysid, s.slot)] = seen.get((s.sysid, s.slot), 0) + 1
        names[i] = f"{plan.map_name}-{who}d{s.slot}" + (f"-{k}" if k > 1 else "")
    return names


def _step_s(a: Cell, b: Cell, smap: SurveyMap, speed_m_s: float, hold_s: float, targets: frozenset[Cell]) -> float:
    """One move's time on the planner's clock: the hold when leaving a target cell, then the flight."""
    return (hold_s if a in targets else 0.0) + move_length_m(a, b, smap.grid.cell_size_m) / speed_m_s


def loop_time_s(loop: tuple[Cell, ...], survey_map: SurveyMap, speed_m_s: float, hold_s: float) -> float:
    """One lap of ``loop`` (first == last) on the planner's clock (that of :func:`.loop.evaluate_loop`)."""
    targets = frozenset(survey_map.target_cells)
    return sum(_step_s(a, b, survey_map, speed_m_s, hold_s, targets) for a, b in zip(loop, loop[1:], strict=False))


def _arc_s(loop: tuple[Cell, ...], i: int, j: int, smap: SurveyMap, speed_m_s: float, hold_s: float) -> float:
    """Time along the loop from index ``i`` forward to index ``j`` (0 when equal)."""
    n = len(loop) - 1
    targets = frozenset(smap.target_cells)
    t = 0.0
    k = i
    while k != j:
        t += _step_s(loop[k], loop[(k + 1) % n], smap, speed_m_s, hold_s, targets)
        k = (k + 1) % n
    return t


def _paths(smap: SurveyMap, base: Cell, join: Cell, leave: Cell,
           hold_m: float = 0.0) -> tuple[tuple[Cell, ...], tuple[Cell, ...]]:
    """Fastest legal paths base -> join and leave -> base (both ends included).

    ``hold_m``: the hold at a target cell passed, in metres (``hold_s * speed_m_s``), the metric the
    planner times its legs in (:mod:`mavsurv.planning.fleet.costs`).
    """
    graph = MoveGraph.build(smap, hold_m=hold_m)
    g = smap.grid
    b, j, lv = g.index(base), g.index(join), g.index(leave)
    legs = [(b, j), (lv, b)]
    try:
        p = graph.paths([leg for leg in legs if leg[0] != leg[1]])
    except ValueError as exc:
        raise InputError(f"fleet mission: {exc}") from None
    up = p[(b, j)] if b != j else (base,)
    down = p[(lv, b)] if lv != b else (base,)
    return up, down


@dataclass(frozen=True, slots=True, kw_only=True)
class SortieRoute:
    """A sortie's cells as a route from its vehicle's pad (``plan.pad_of``).

    Attributes:
        route: the cells (``loop_span`` set when a whole lap is flown).
        laps: whole laps between join and leave.
        join_at: the index in ``route.cells`` of the join point.
        wait_s: the schedule's time before ``join_s`` beyond the climb and the take-off leg.
    """

    route: Route
    laps: int
    join_at: int
    wait_s: float


def sortie_route(plan: FleetPlan, survey_map: SurveyMap, sortie: Sortie) -> SortieRoute:
    """The sortie's cells as a route from its vehicle's pad (with its ``loop_span``), its laps and its wait.

    Raises:
        InputError: the sortie's slot, indices or times do not fit its loop.
    """
    if sortie not in plan.sorties:
        raise InputError(f"{_who(plan, sortie)}: not in the fleet plan")
    drone: DroneLoop = plan.drones[sortie.slot - 1]
    loop = drone.loop
    n = len(loop) - 1
    for key, idx in (("join_index", sortie.join_index), ("leave_index", sortie.leave_index)):
        if not 0 <= idx <= n:
            raise InputError(f"{_who(plan, sortie)}: {key} {idx} is not on the slot's loop of {n} moves")
    ji, li = sortie.join_index % n, sortie.leave_index % n
    pad = plan.pad_of(sortie.sysid)
    smap = replace(survey_map, start=pad) if survey_map.start != pad else survey_map
    speed, hold = plan.speed_m_s, plan.hold_s
    arc = _arc_s(loop, ji, li, smap, speed, hold)
    flown = sortie.leave_s - sortie.join_s
    lap = drone.loop_time_s
    laps = round((flown - arc) / lap) if lap > 0 else 0
    slack = flown - arc - laps * lap
    tolerance = 0.05 * lap + hold + 1.0
    if laps < 0 or abs(slack) > tolerance:
        raise InputError(
            f"{_who(plan, sortie)}: join to leave is {flown:.1f} s, which is no whole number of laps of "
            f"{lap:.1f} s plus the {arc:.1f} s from loop index {ji} to {li} (off by {slack:.1f} s)")
    if laps == 0 and ji == li:
        raise InputError(f"{_who(plan, sortie)}: it joins and leaves at loop index {ji} without flying the loop")
    up, down = _paths(smap, pad, loop[ji], loop[li], hold * speed)
    ring = tuple(loop[(ji + k) % n] for k in range(n + 1))  # the loop from the join point, closed
    arc_cells = tuple(loop[(ji + k) % n] for k in range(1, (li - ji) % n + 1))
    if laps >= 1:
        cells = (*up, *ring[1:], *arc_cells, *down[1:])
        span: tuple[int, int] | None = (len(up) - 1, len(up) - 1 + n)
    else:
        cells = (*up, *arc_cells, *down[1:])
        span = None
    targets = frozenset(smap.target_cells)
    alt = plan.spec.altitude_m(sortie.sysid, survey_map.altitude_m)
    reach_s = alt / CLIMB_M_S + sum(_step_s(a, b, smap, speed, hold, targets) for a, b in zip(up, up[1:], strict=False))
    wait = sortie.join_s - sortie.takeoff_s - reach_s
    try:
        route = Route(survey_map=smap, cells=cells, method=f"fleet:{plan.solver}", loop_span=span)
    except ValueError as exc:
        raise InputError(f"{_who(plan, sortie)}: {exc}") from None
    return SortieRoute(route=route, laps=laps, join_at=len(up) - 1, wait_s=wait)


def sortie_mission(plan: FleetPlan, survey_map: SurveyMap, sortie: Sortie, *,
                   options: MissionOptions | None = None, limits: Limits | None = None,
                   name: str | None = None) -> Mission:
    """The mission of one sortie (see the module text); :func:`fleet_missions` gives all of them.

    Args:
        plan: the fleet plan.
        survey_map: the map it was planned over.
        sortie: one of ``plan.sorties``.
        options: builder options (payload, fence, autopilot, holds); the altitude is the vehicle's
            layer above ``options.altitude_m`` (None: the map's), the speed and target hold are the
            plan's (the schedule's clock), and the loop count is the sortie's.
        limits: pre-flight limits (default :class:`Limits` with the endurance as battery budget).
        name: the mission's name (default from :func:`sortie_names`).

    Raises:
        InputError: a sortie that does not fit its loop or a mission that fails a pre-flight check.
    """
    return _build(plan, survey_map, sortie, options, limits, name).mission


def _build(plan: FleetPlan, survey_map: SurveyMap, sortie: Sortie, options: MissionOptions | None,
           limits: Limits | None, name: str | None) -> SortieMission:
    opts = options or MissionOptions()
    if name is None:
        name = sortie_names(plan)[plan.sorties.index(sortie)] if sortie in plan.sorties else "sortie"
    sr = sortie_route(plan, survey_map, sortie)
    route, laps, wait = sr.route, sr.laps, sr.wait_s
    base_alt = opts.altitude_m if opts.altitude_m is not None else survey_map.altitude_m
    alt = plan.spec.altitude_m(sortie.sysid, base_alt)
    px4 = replace(opts, autopilot="px4", altitude_m=alt, speed_m_s=plan.speed_m_s, hold_s=plan.hold_s,
                  loop=laps - 1 if laps > 1 else None, simplify=False)
    try:
        mission = build_mission(route, px4)
    except InputError as exc:
        raise InputError(f"{name} ({_who(plan, sortie)}): {exc}") from None
    if wait >= MIN_WAIT_S:
        mission = _hold_at_join(mission, route, sr.join_at, wait)
    mission = replace(mission, name=name)
    lim = limits or Limits(max_flight_s=plan.spec.endurance_s)
    bad = errors(check_mission(mission, VehicleFacts.offline(mission), lim))
    if bad:
        why = bad[0].line()
        if limits is None:  # the default limits: no command-line option of `plan` sets them
            why = re.sub(r" \(--[a-z-]+\)", "", why)
        if bad[0].check == "mission time" and limits is None:
            why = (f"mission time: about {mission_time_s(mission):,.0f} s with the climb to {alt:g} m and the "
                   f"descent, more than the fleet's endurance_s {plan.spec.endurance_s:g} s (the schedule gives "
                   f"this sortie {sortie.duration_s:.0f} s)")
        raise InputError(f"{name} ({_who(plan, sortie)}): {why}"
                         + (f" (and {len(bad) - 1} more failed checks)" if len(bad) > 1 else ""))
    mission = convert_autopilot(mission, opts.autopilot)
    return SortieMission(name=name, sortie=sortie, mission=mission, laps=laps,
                         wait_s=wait if wait >= MIN_WAIT_S else 0.0, altitude_m=alt)


def _hold_at_join(mission: Mission, route: Route, i0: int, wait_s: float) -> Mission:
    """Add ``wait_s`` to the hold of the waypoint at route cell ``i0``, the join (flown once, before the loop).

    The builder writes one NAV_WAYPOINT per route cell (``simplify`` off), in order.
    """
    lat, lon = route.survey_map.grid.cell_to_latlon(route.cells[i0])
    seen = 0
    items = list(mission.items)
    for k, it in enumerate(items):
        if it.command != MavCmd.NAV_WAYPOINT:
            continue
        if seen == i0:
            if abs(it.lat_deg - lat) > 1e-6 or abs(it.lon_deg - lon) > 1e-6:
                break  # numbering not as expected: refused below rather than a hold in the wrong place
            items[k] = replace(it, param1=(it.param1 if math.isfinite(it.param1) else 0.0) + wait_s)
            return replace(mission, items=tuple(items))
        seen += 1
    raise InputError(f"{mission.name}: the join waypoint was not found in the mission (internal)")


def fleet_missions(plan: FleetPlan, survey_map: SurveyMap, *, options: MissionOptions | None = None,
                   limits: Limits | None = None) -> list[SortieMission]:
    """Every sortie's mission, in ``plan.sorties`` order, all checked before any is returned.

    Raises:
        InputError: the first sortie that does not make a mission (one line naming it).
    """
    names = sortie_names(plan)
    return [_build(plan, survey_map, s, options, limits, nm) for s, nm in zip(plan.sorties, names, strict=True)]


def first_sorties(plan: FleetPlan) -> dict[int, int]:
    """For each vehicle (sysid), the index in ``plan.sorties`` of its first sortie (earliest take-off)."""
    out: dict[int, int] = {}
    for i, s in sorted(enumerate(plan.sorties), key=lambda p: (p[1].takeoff_s, p[0])):
        out.setdefault(s.sysid, i)
    return dict(sorted(out.items()))
