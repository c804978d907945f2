"""Re-plan a fleet that lost a vehicle, in the emulated flight and for real vehicles (issue 19, item 5).

:func:`replanner` is the re-plan ``fly --fail-drone`` uses: :func:`~mavsurv.planning.fleet.plan.plan_fleet`
over the reduced fleet (:func:`~mavsurv.flight.fleet_fly.one_vehicle_fewer`), by default its
``split`` method (the best single loop cut into equal-time arcs, with its relief schedule: a few
milliseconds, the **fast re-plan path**; the plan's ``solver`` says ``split``); ``method="improved"``
runs every solver with ``budget_s`` each (about 3 s on the yard test map, measured; over 5 s on a
loaded machine is possible, and the report says when).

:class:`LossReplanner` is the same path for real vehicles: a
:class:`~mavsurv.link.heartbeat_watch.HeartbeatWatch` on the fleet's link; when a vehicle's
HEARTBEAT stops for longer than the timeout, the remaining vehicles' fleet is re-planned and
``on_replan(ReplanResult)`` is called (from the watch's thread), which uploads the new missions
(``upload --fleet``'s uploader, or :func:`mavsurv.mission.fleet_missions.fleet_missions` +
VehicleLink).  The new plan's system ids 1..V-1 map onto the remaining vehicles in ascending order
(``sysid_of``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from mavsurv.errors import InputError
from mavsurv.flight.fleet_schedule import one_vehicle_fewer
from mavsurv.link.address import Address
from mavsurv.link.heartbeat_watch import DEFAULT_HEARTBEAT_TIMEOUT_S, HeartbeatWatch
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


@dataclass(frozen=True, slots=True, kw_only=True)
class ReplanResult:
    """A re-plan after losing ``lost`` (a system id of the fleet before it)."""

    lost: int
    silent_s: float
    plan: FleetPlan
    wall_s: float
    sysid_of: dict[int, int]


class LossReplanner:
    """Watch a real fleet's HEARTBEATs and re-plan when a vehicle stops (see the module text).

    Args:
        address: the fleet's link.
        plan: the plan being flown.
        replan: reduced fleet -> its plan (:func:`replanner`).
        on_replan: told each :class:`ReplanResult` (in the watch's thread).
        timeout_s: silence that counts as a loss.
        sysids: the vehicles flying now (default the plan's 1..V).
    """

    def __init__(self, address: Address, plan: FleetPlan, replan: Callable[[FleetSpec], FleetPlan],
                 on_replan: Callable[[ReplanResult], None], *, timeout_s: float = DEFAULT_HEARTBEAT_TIMEOUT_S,
                 sysids: Iterable[int] | None = None) -> None:
        self.plan = plan
        self.alive = sorted(sysids if sysids is not None else plan.spec.sysids())
        self._replan = replan
        self._on_replan = on_replan
        self._lock = threading.Lock()
        self.results: list[ReplanResult] = []
        self.errors: list[str] = []
        self.watch = HeartbeatWatch(address, self._lost, timeout_s=timeout_s, expected=self.alive)

    def _lost(self, sysid: int, silent_s: float) -> None:
        with self._lock:
            if sysid not in self.alive:
                return
            try:
                spec = one_vehicle_fewer(self.plan.spec)
            except InputError as exc:
                self.errors.append(f"vehicle {sysid} lost: {exc}")
                return
            t0 = time.monotonic()
            try:
                new = self._replan(spec)
            except Exception as exc:
                self.errors.append(f"vehicle {sysid} lost, re-plan failed: {exc}")
                return
            wall = time.monotonic() - t0
            self.alive = [s for s in self.alive if s != sysid]
            res = ReplanResult(lost=sysid, silent_s=silent_s, plan=new, wall_s=wall,
                               sysid_of=dict(zip(new.spec.sysids(), self.alive, strict=False)))
            self.plan = new
            self.results.append(res)
        self._on_replan(res)

    def __enter__(self) -> LossReplanner:
        self.watch.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.watch.close()


def upload_replanned(result: ReplanResult, survey_map: SurveyMap, address_of: Callable[[int], str], *,
                     options: object = None, timeout_s: float = 10.0) -> dict[int, str | None]:
    """Upload each remaining vehicle's first sortie of the new plan (verified); per vehicle None or the error.

    Starting them is the schedule's business (``upload --fleet --start``); a vehicle in the air
    takes the new mission at once on PX4 (a mission upload in flight replaces the current one).
    """
    from mavsurv.errors import MavsurvError
    from mavsurv.link import LinkParams, VehicleLink
    from mavsurv.mission.fleet_missions import fleet_missions

    missions = fleet_missions(result.plan, survey_map, options=options)  # type: ignore[arg-type]
    first: dict[int, int] = {}
    for i, s in sorted(enumerate(result.plan.sorties), key=lambda p: p[1].takeoff_s):
        first.setdefault(s.sysid, i)
    out: dict[int, str | None] = {}
    for new, i in sorted(first.items()):
        sysid = result.sysid_of[new]
        try:
            with VehicleLink.connect(f"udpout:{address_of(sysid)}", timeout_s=timeout_s, params=LinkParams(),
                                     target_sysid=sysid) as link:
                link.upload(missions[i].mission, fence=False, verify=True)
            out[sysid] = None
        except MavsurvError as exc:
            out[sysid] = str(exc)
    return out
