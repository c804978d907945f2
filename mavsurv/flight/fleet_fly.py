"""Fly a fleet plan on the emulated fleet, relief included, and measure it (issue 19, items 4 and 5).

:func:`fly_fleet` starts an :class:`~mavsurv.emulator.fleet.EmulatedFleet` (one UDP port
for all vehicles, like a mesh radio, or a port each), connects one
:class:`~mavsurv.flight.fleet_vehicle.VehicleWorker` (a VehicleLink, real MAVLink over
loopback) per vehicle and flies the relief schedule with the one scheduler real vehicles use too
(:class:`~mavsurv.flight.fleet_schedule.ScheduleRunner`), on the fleet's simulated clock
(:class:`FleetSimClock`):

* the schedule's sorties repeat every ``schedule_period_s``: sortie ``s`` of period ``k``
  takes off at ``s.takeoff_s + k * period`` (k = 0, 1, ...) until ``hours`` are flown;
* a vehicle gets its next sortie's mission (:func:`mavsurv.mission.fleet_missions.sortie_mission`)
  once it is on the ground and disarmed, and is started (arm, MISSION_START) at its take-off
  time, less the start latency measured on the previous starts (in sim seconds); a start waits
  for a swapped battery (>= :data:`FULL_PCT`) and for its pad (``plan.pad_of``, its home) to be
  clear by the planner's rule (:func:`mavsurv.planning.fleet.clearance.takeoff_clear`, on telemetry
  and the missions from MISSION_CURRENT on); a start after its time counts as late;
* while any upload or start runs, the fleet's clock runs at :data:`JOB_SPEEDUP` (measured on this
  machine: a 146-item upload to one of three vehicles took 0.18 s of wall time at 1x, 0.3 s at 5x,
  0.23 s at 20x and 4.4 s at 60x, where the emulator's loop no longer keeps up), so that the
  mission protocol takes about the simulated time it takes a real fleet, not a minute;
* **a lost drone** (``fail=(K, T)``, :meth:`EmulatedFleet.fail`): once vehicle K is seen on
  the ground after T, the remaining vehicles re-plan (``replan``, timed in wall seconds)
  with one vehicle fewer; the new schedule starts at the sim time the re-plan ended: the
  vehicles in the air get their new sortie's mission in flight (uploaded, then MISSION_START
  0), the others follow the new schedule from the ground.  Airborne vehicles take the new
  plan's first sorties (system ids 1, 2, ... of the new plan, in the order airborne first).

Measurement (:mod:`mavsurv.flight.fleet_measure`): per target the worst revisit by any
vehicle over the steady state of each plan: before a loss from
:func:`~mavsurv.flight.fleet_measure.steady_start_s` to the loss; after it from the re-plan
plus the new schedule's latest first landing (every first sortie of the new plan, the ones
begun in the air included, is over by then) to the end.  Per vehicle its sorties, battery at
landing and distance; the minimum separation over the whole flight.
"""

from __future__ import annotations

import math
import time
from typing import Any

from mavsurv.errors import InputError, LinkError
from mavsurv.flight.fleet_replan import ReplanFn, one_vehicle_fewer, switch_to_replan
from mavsurv.flight.fleet_report import FleetFlightReport, flight_report
from mavsurv.flight.fleet_schedule import FULL_PCT, ScheduleRunner, StatusFn
from mavsurv.flight.fleet_vehicle import VehicleWorker
from mavsurv.flight.fly import mission_acceptance_radius_m
from mavsurv.mission.fleet_missions import SortieMission, fleet_missions
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.survey.survey_map import SurveyMap

__all__ = ["FULL_PCT", "JOB_SPEEDUP", "FleetSimClock", "fly_fleet", "one_vehicle_fewer"]

#: The simulated clock's speed-up while a vehicle's upload or start runs (see the module text).
JOB_SPEEDUP = 5.0


def _missions(plan: FleetPlan, survey_map: SurveyMap, options: Any) -> list[SortieMission]:
    return fleet_missions(plan, survey_map, options=options)


def fly_fleet(
    plan: FleetPlan,
    survey_map: SurveyMap,
    *,
    hours: float,
    speedup: float = 20.0,
    port_per_vehicle: bool = False,
    fail: tuple[int, float] | None = None,
    replan: ReplanFn | None = None,
    mission_options: Any = None,
    status: StatusFn | None = None,
    stall_timeout_s: float = 60.0,
) -> FleetFlightReport:
    """Fly ``plan`` on an emulated fleet for ``hours`` of simulated time and measure it (see the module text).

    Args:
        plan: the fleet plan (its sorties' missions are built before anything starts).
        survey_map: the map it was planned over (targets, base).
        hours: simulated flight time from the schedule's start.
        speedup: requested sim seconds per wall second (the fleet's telemetry ceiling may lower it).
        port_per_vehicle: a UDP port each instead of one shared one.
        fail: (sysid, T): that vehicle lands T sim seconds after the schedule's start and stays down.
        replan: the re-plan after a loss (needed with ``fail``): the reduced fleet -> its plan.
        mission_options: :class:`~mavsurv.mission.builder.MissionOptions` for the sortie missions.
        status: progress lines.
        stall_timeout_s: wall seconds without simulated time advancing before giving up.

    Raises:
        InputError: a sortie makes no mission, or ``fail`` names no vehicle of the fleet.
        LinkError: a vehicle NACKed, went silent, or a start was refused.
    """
    from mavsurv.emulator.fleet import EmulatedFleet  # the emulator is needed only here

    say = status or (lambda _m: None)
    spec = plan.spec
    if not (math.isfinite(hours) and hours > 0):
        raise InputError(f"--hours {hours} not understood (a time > 0)")
    if fail is not None:
        if fail[0] not in spec.sysids():
            raise InputError(f"--fail-drone {fail[0]}@{fail[1]:g}: no vehicle {fail[0]} in a fleet of "
                             f"{spec.vehicles} (system ids 1..{spec.vehicles})")
        if not (math.isfinite(fail[1]) and 0 <= fail[1] < hours * 3600.0):
            raise InputError(f"--fail-drone {fail[0]}@{fail[1]:g}: the time must lie within the --hours flown")
        if replan is None:
            raise InputError("--fail-drone needs a re-planner")
        one_vehicle_fewer(spec)  # refuse a one-drone fleet before flying
    missions = _missions(plan, survey_map, mission_options)
    m0 = missions[0].mission
    home = (m0.home_lat_deg, m0.home_lon_deg, m0.home_alt_m)  # the base
    pads = {sid: survey_map.grid.cell_to_latlon(plan.pad_of(sid)) for sid in spec.sysids()}  # each one's home
    targets = {t.name: survey_map.grid.cell_to_latlon(t.cell) for t in survey_map.targets}
    radius = max(mission_acceptance_radius_m(m.mission) for m in missions)
    wall0 = time.monotonic()
    with EmulatedFleet(spec.vehicles, port_per_vehicle=port_per_vehicle, speedup=speedup,
                       home=[(*pads[sid], home[2]) for sid in spec.sysids()],
                       endurance_s=spec.endurance_s, swap_s=spec.swap_s) as fleet:
        if fleet.effective_speedup < speedup:
            say(f"speed-up {speedup:g} limited to {fleet.effective_speedup:g} by the fleet's position telemetry")
        workers = {sid: VehicleWorker(sid, fleet.address_of(sid)) for sid in spec.sysids()}
        clock = FleetSimClock(fleet, stall_timeout_s)
        try:
            run = ScheduleRunner(clock, workers, say, (home[0], home[1]), spec.layer_m,
                                 max(radius, 0.5 * survey_map.grid.cell_size_m), plan.speed_m_s)
            run.pads = pads
            origin, end_s = run.begin(plan, survey_map, missions, {s: s for s in spec.sysids()},
                                      duration_s=hours * 3600.0)
            fail_at = None if fail is None else (fail[0], origin + fail[1])
            if fail_at is not None:
                fleet.fail(*fail_at)
            assert replan is not None or fail_at is None
            replanned = run.fly(end_s, _lost_after(run, fail_at), lambda remaining, airborne: switch_to_replan(
                run, plan, survey_map, replan, remaining, airborne,  # type: ignore[arg-type]
                lambda p: _missions(p, survey_map, mission_options), say, end_s))
        finally:
            for w in workers.values():
                w.close()
        effective = clock.effective or fleet.effective_speedup
    wall = time.monotonic() - wall0
    return flight_report(plan, survey_map, {sid: (w.samples, w.battery) for sid, w in workers.items()},
                         targets, radius, origin, end_s, fail, fail_at, replanned,
                         {sid: v.late_s for sid, v in run.vehicles.items()}, effective, wall)


class FleetSimClock:
    """The emulated fleet's simulated clock, run at :data:`JOB_SPEEDUP` while any job runs."""

    unit = " (sim)"

    def __init__(self, fleet: Any, stall_s: float) -> None:
        self.fleet = fleet
        self.speedup = float(fleet.speedup)
        self.effective = 0.0  # the largest speed-up the clock ran at between jobs
        self.stall_s = stall_s
        self._last = (-1.0, time.monotonic())

    def now_s(self) -> float:
        """The fleet's simulated time."""
        return float(self.fleet.sim_time_s())

    def vehicle_time_s(self, worker: VehicleWorker) -> float:
        """The vehicle's last position sample's time (the fleet stamps it from its one clock)."""
        return worker.sim_time_s

    def pace(self, busy: bool) -> None:
        """The clock at :data:`JOB_SPEEDUP` while any job runs, else at the requested speed-up."""
        if not busy:
            self.effective = max(self.effective, float(self.fleet.effective_speedup))
        want = min(self.speedup, JOB_SPEEDUP) if busy else self.speedup
        if self.fleet.speedup != want:
            self.fleet.speedup = want

    def check(self, now_s: float) -> None:
        """Raise :class:`LinkError` when simulated time has not advanced for ``stall_s`` wall seconds."""
        last_t, last_wall = self._last
        if now_s > last_t:
            self._last = (now_s, time.monotonic())
        elif time.monotonic() - last_wall > self.stall_s:
            raise LinkError(f"the emulated fleet's clock stopped at {now_s:.1f} s (sim)")


def _lost_after(run: ScheduleRunner, fail: tuple[int, float] | None) -> Any:
    """The failing vehicle, once: when it is seen on the ground after its failure time."""
    if fail is None:
        return None
    done = [False]

    def lost(now: float) -> int | None:
        if done[0] or now < fail[1]:
            return None
        w = run.vehicles[fail[0]].worker
        if w.on_ground and w.sim_time_s >= fail[1]:
            done[0] = True
            return fail[0]
        return None
    return lost
