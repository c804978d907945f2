"""A map planned into the mission that flies: the one path of ``check``, ``upload`` and ``fly --grid``.

:func:`plan_mission` plans the map's objective with the given method and seed (route: the
learner or the exact solver of :mod:`mavsurv.planning.planner`; tour and patrol:
:func:`mavsurv.planning.patrol.plan_loop` at the mission's speed and holds), and
:meth:`PlannedMission.mission` builds the mission in an autopilot's numbering.  Planning
and numbering are two steps so that ``upload`` can plan before it connects and number the
mission once the vehicle has said what it is; ``check`` and ``fly`` take the same two steps
with the same options and defaults, so what ``check`` judges is what ``upload`` sends and
``fly`` flies.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from mavsurv.errors import InputError
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.items import Autopilot, Mission
from mavsurv.planning.patrol.plan import LOOP_METHODS as PLANNER_LOOP_METHODS
from mavsurv.planning.planner import METHODS
from mavsurv.planning.route import Route
from mavsurv.survey.survey_map import SurveyMap

if TYPE_CHECKING:
    from mavsurv.planning.patrol.plan import LoopPlan

#: Methods of the route objective, and of the tour and patrol objectives: the planners' own tables.
ROUTE_METHODS: tuple[str, ...] = tuple(METHODS)
LOOP_METHODS: tuple[str, ...] = tuple(PLANNER_LOOP_METHODS)


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannedMission:
    """A map's plan and the builder options its mission is made with.

    Attributes:
        route: the planned route (``route.survey_map`` is the map).
        loop: the tour/patrol plan (its time lags), None for the route objective.
        options: the mission-builder options; :meth:`mission` replaces only the numbering.
        notes: what the route planner did about a shortfall (e.g. its fallback), one sentence each.
    """

    route: Route
    loop: LoopPlan | None
    options: MissionOptions
    notes: tuple[str, ...] = ()

    def mission(self, autopilot: Autopilot | None = None) -> Mission:
        """The mission in ``autopilot``'s numbering (None: ``options.autopilot``).

        Raises:
            InputError: options the autopilot cannot express (``--loop forever`` on PX4, ...).
        """
        opts = self.options if autopilot is None else replace(self.options, autopilot=autopilot)
        return build_mission(self.route, opts)


def plan_mission(survey_map: SurveyMap, *, method: str = "improved", seed: int = 0,
                 options: MissionOptions | None = None, progress: Any = None, warm: Any = None) -> PlannedMission:
    """Plan ``survey_map``'s objective for a mission built with ``options``.

    Args:
        survey_map: the map; its ``objective`` (route, tour or patrol) is the one planned.
        method: a method of that objective (:data:`ROUTE_METHODS` or :data:`LOOP_METHODS`).
        seed: the planner's seed; same seed, same plan.
        options: the mission-builder options (None: the defaults); a loop is planned at
            their ``speed_m_s`` and ``hold_s``, the time lags' clock.
        progress: ``progress(done, total)`` of the route learner.
        warm: a usable old plan (:class:`mavsurv.planning.patrol.warm.WarmStart`) to re-plan a
            tour/patrol from (:func:`mavsurv.planning.patrol.replan.replan_loop`); None: a cold plan.

    Raises:
        InputError: a method the objective does not offer, or a map too large for the route tables.
        PlanShortfall: the route learner was capped, did not converge or missed the end (exit 1).
    """
    opts = options if options is not None else MissionOptions()
    goal = survey_map.objective
    if goal != "route":
        if method not in LOOP_METHODS:
            raise InputError(f"--method {method} is for the route objective; {goal} takes "
                             f"{' or '.join(LOOP_METHODS)}")
        if warm is not None:
            from mavsurv.planning.patrol.replan import replan_loop

            lp = replan_loop(survey_map, warm, seed=seed, speed_m_s=opts.speed_m_s, hold_s=opts.hold_s)
            return PlannedMission(route=lp.route, loop=lp, options=opts)
        from mavsurv.planning.patrol import plan_loop

        lp = plan_loop(survey_map, method=method, seed=seed, speed_m_s=opts.speed_m_s, hold_s=opts.hold_s)
        return PlannedMission(route=lp.route, loop=lp, options=opts)
    if method not in ROUTE_METHODS:
        raise InputError(f"--method {method} not understood (choose from {', '.join(ROUTE_METHODS)})")
    from mavsurv.planning.limits import check_size
    from mavsurv.planning.planner import plan

    check_size(survey_map)  # refused before any table is allocated
    result = plan(survey_map, method=method, seed=seed, progress=progress)
    # the verdict of `mavsurv plan`: a capped, unconverged or end-missing plan builds no mission
    result.require_usable(hint="no mission built (`mavsurv plan --allow-partial --out DIR` keeps the plan)")
    return PlannedMission(route=result.route, loop=None, options=opts, notes=tuple(result.notes))
