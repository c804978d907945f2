"""Re-plan a fleet that lost a vehicle, in the emulated flight and for real vehicles (issue 19, item 5).

:func:`replanner` is the re-plan ``fly --fail-drone`` uses: :func:`~mavsurv.planning.fleet.plan.plan_fleet`
over the reduced fleet (:func:`~mavsurv.flight.fleet_schedule.one_vehicle_fewer`), by default its
``split`` method (the best single loop cut into equal-time arcs, with its relief schedule: a few
milliseconds, the **fast re-plan path**; the plan's ``solver`` says ``split``); ``method="improved"``
runs every solver with ``budget_s`` each (about 3 s on the yard test map, measured; over 5 s on a
loaded machine is possible, and the report says when).

Real vehicles (``upload --fleet --replan-on-loss``, ``watch --fleet --replan-on-loss``) take the same
re-plan through the one schedule runner: :mod:`mavsurv.flight.fleet_live` detects the loss from each
vehicle's own link (no HEARTBEAT for the timeout) and
:func:`~mavsurv.flight.fleet_schedule.switch_to_replan` uploads, verifies and starts the new missions.
"""

from __future__ import annotations

from collections.abc import Callable

from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.survey_map import SurveyMap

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
