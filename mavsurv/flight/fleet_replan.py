"""Re-plan a fleet that lost a vehicle, in the emulated flight and for real vehicles (issue 19, item 5).

:func:`replanner` is the re-plan ``fly --fail-drone`` uses: :func:`~mavsurv.planning.fleet.plan.plan_fleet`
over the reduced fleet (:func:`one_vehicle_fewer`), by default its
``split`` method (the best single loop cut into equal-time arcs, with its relief schedule: a few
milliseconds, the **fast re-plan path**; the plan's ``solver`` says ``split``); ``method="improved"``
runs every solver with ``budget_s`` each (about 3 s on the yard test map, measured; over 5 s on a
loaded machine is possible, and the report says when).

Real vehicles (``upload --fleet --replan-on-loss``, ``watch --fleet --replan-on-loss``) take the same
re-plan through the one schedule runner: :mod:`mavsurv.flight.fleet_live` detects the loss from each
vehicle's own link (no HEARTBEAT for the timeout) and
:func:`switch_to_replan` uploads, verifies and starts the new missions.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

from mavsurv.errors import InputError
from mavsurv.flight.fleet_schedule import ScheduleRunner, StatusFn
from mavsurv.mission.fleet_missions import SortieMission
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.planning.fleet.tracks import clear_takeoffs
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.survey_map import SurveyMap

ReplanFn = Callable[[FleetSpec], FleetPlan]

REPLAN_METHODS = ("split", "improved")
#: Each solver's budget when the re-plan runs ``improved`` (the 5 s goal is the whole re-plan's).
REPLAN_BUDGET_S = 1.0


def replanner(survey_map: SurveyMap, *, speed_m_s: float, hold_s: float, seed: int = 0,
              method: str = "split", budget_s: float = REPLAN_BUDGET_S) -> Callable[[FleetSpec], FleetPlan]:
    """The re-plan of a reduced fleet (see the module text)."""
    if method not in REPLAN_METHODS:
        raise ValueError(f"method={method!r} not understood ({', '.join(REPLAN_METHODS)}).")
    from mavsurv.planning.fleet.plan import plan_fleet

    def run(spec: FleetSpec) -> FleetPlan:
        return plan_fleet(survey_map, spec, seed=seed, speed_m_s=speed_m_s, hold_s=hold_s, method=method,
                          time_limit_s=budget_s if method == "improved" else None)
    return run


def one_vehicle_fewer(spec: FleetSpec) -> FleetSpec:
    """The fleet after losing a vehicle: one spare fewer if there is one, else one drone fewer."""
    if spec.spares > 0:
        return replace(spec, spares=spec.spares - 1)
    if spec.drones <= 1:
        raise InputError("a fleet of one drone cannot lose it and go on (--fail-drone needs 2 or more)")
    return replace(spec, drones=spec.drones - 1)


def on_pads(plan: FleetPlan, plan2: FleetPlan, sysid_of: Mapping[int, int], smap: SurveyMap) -> FleetPlan:
    """The re-plan ``plan2`` flown from the pads the vehicles stand on (``sysid_of``: its sysid -> the vehicle's).

    The vehicles stay where ``plan`` put them, so the new plan's pads are theirs and its take-offs
    are cleared again (:func:`~mavsurv.planning.fleet.tracks.clear_takeoffs`); a plan without pads is kept.
    """
    if not plan.pads:
        return plan2
    plan2 = replace(plan2, pads=tuple(plan.pad_of(sysid_of[k]) for k in plan2.spec.sysids()))
    return replace(plan2, sorties=clear_takeoffs(plan2, smap))


def switch_to_replan(run: ScheduleRunner, plan: FleetPlan, smap: SurveyMap, replan: ReplanFn, remaining: list[int],
                     airborne: list[int], missions_of: Callable[[FleetPlan], list[SortieMission]], say: StatusFn,
                     end_s: float, *, battery_guard: bool = False) -> dict[str, Any]:
    """Re-plan ``plan``'s fleet without one vehicle and switch the remaining ones to the new schedule.

    The new plan's system ids 1, 2, ... go to the remaining vehicles, airborne first; the airborne
    ones among the new plan's first take-offs get their new mission in flight, the others start
    from the ground (:meth:`ScheduleRunner.begin`).  ``battery_guard`` (real vehicles): an airborne
    vehicle whose reported charge (x the endurance) does not cover its new sortie returns home instead
    (its first new sortie is left unflown; it flies its next from the ground).  ``wall_s`` is the re-plan's wall time,
    ``switch_wall_s`` the whole switch's (re-plan, missions, uploads, verified read-backs).
    """
    t0 = time.monotonic()
    spec2 = one_vehicle_fewer(plan.spec)
    plan2 = replan(spec2)
    wall = time.monotonic() - t0
    order = airborne + [s for s in remaining if s not in airborne]
    sysid_of = dict(zip(plan2.spec.sysids(), order, strict=True))
    plan2 = on_pads(plan, plan2, sysid_of, smap)
    missions2 = missions_of(plan2)
    t_first = min(s.takeoff_s for s in plan2.sorties)
    flies_first = {sysid_of[s.sysid] for s in plan2.sorties if s.takeoff_s <= t_first + 1e-6}
    in_air = frozenset(s for s in airborne if s in flies_first)
    if battery_guard:
        need: dict[int, float] = {}
        for s in sorted(plan2.sorties, key=lambda x: x.takeoff_s):
            need.setdefault(sysid_of[s.sysid], s.land_s - s.takeoff_s)
        for sid in sorted(in_air):
            pct = run.vehicles[sid].worker.battery_pct
            if pct is not None and pct / 100.0 * plan2.spec.endurance_s < need[sid]:
                in_air -= {sid}
                say(f"vehicle {sid}: battery {pct:g} % does not cover its new sortie ({need[sid]:.0f} s): it returns "
                    "home and flies its next sortie from the ground")
    origin, _end = run.begin(plan2, smap, missions2, sysid_of, end_s=end_s, in_air=in_air)
    switch = time.monotonic() - t0
    say(f"re-planned in {wall:.2f} s (wall) by {plan2.solver}: worst weighted time lag "
        f"{plan2.worst_weighted_time_lag_s:.1f} s; new missions uploaded in flight to "
        f"{', '.join(map(str, sorted(in_air))) or 'none'}; the new schedule began {switch:.2f} s (wall) "
        "after the loss was seen")
    return {"plan": plan2, "wall_s": wall, "switch_wall_s": switch, "start_s": origin, "sysid_of": sysid_of,
            "in_air": sorted(in_air)}
