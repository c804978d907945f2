"""Fly a fleet plan on the emulated fleet, relief included, and measure it (issue 19, items 4 and 5).

:func:`fly_fleet` starts an :class:`~mavsurv.emulator.fleet.EmulatedFleet` (one UDP port for all
vehicles, like a mesh radio, or a port each), connects one :class:`~.fleet_vehicle.VehicleWorker`
(a VehicleLink, real MAVLink over loopback) per vehicle and flies the relief schedule in sim time:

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
from collections.abc import Callable, Mapping
from concurrent.futures import Future
from dataclasses import dataclass, field, replace
from typing import Any

from mavsurv.errors import InputError, LinkError
from mavsurv.flight.fleet_measure import AIRBORNE_ALT_M
from mavsurv.flight.fleet_report import FleetFlightReport, flight_report
from mavsurv.flight.fleet_vehicle import VehicleWorker, route_ahead
from mavsurv.flight.fly import mission_acceptance_radius_m
from mavsurv.flight.timelag import horizontal_distance_m, local_xy
from mavsurv.mission.fleet_missions import SortieMission, fleet_missions
from mavsurv.mission.items import MavCmd, Mission
from mavsurv.planning.fleet.clearance import Neighbour, climb_window_s, closest_ahead_m, takeoff_clear
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.planning.fleet.tracks import clear_takeoffs
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.survey_map import SurveyMap

#: A start waits until the battery reports this much (a swapped pack).
FULL_PCT = 95.0
#: The simulated clock's speed-up while a vehicle's upload or start runs (see the module text).
JOB_SPEEDUP = 5.0
StatusFn = Callable[[str], None]
ReplanFn = Callable[[FleetSpec], FleetPlan]


def one_vehicle_fewer(spec: FleetSpec) -> FleetSpec:
    """The fleet after losing a vehicle: one spare fewer if there is one, else one drone fewer."""
    if spec.spares > 0:
        return replace(spec, spares=spec.spares - 1)
    if spec.drones <= 1:
        raise InputError("a fleet of one drone cannot lose it and go on (--fail-drone needs 2 or more)")
    return replace(spec, drones=spec.drones - 1)


@dataclass(slots=True)
class _Slot:
    """One scheduled sortie instance for one vehicle (actual sysid)."""

    takeoff_s: float
    mission: Mission
    label: str
    plan_index: int
    join_ll: tuple[float, float]
    out_s: float  # planned take-off to join, the hold at the join included
    wait_s: float  # that hold
    cruise_m: float  # the take-off altitude (the vehicle's layer)


@dataclass(slots=True)
class _Vehicle:
    worker: VehicleWorker
    queue: list[_Slot] = field(default_factory=list)
    phase: str = "idle"  # idle, uploading, ready, starting, flying, down
    job: Future[Any] | None = None
    current: _Slot | None = None
    started: int = 0
    late_s: list[float] = field(default_factory=list)
    flying_since_s: float = 0.0
    joined: bool = True


def _instances(plan: FleetPlan, smap: SurveyMap, missions: list[SortieMission], start_s: float, end_s: float,
               sysid_of: Mapping[int, int]) -> dict[int, list[_Slot]]:
    """Every sortie of every period from ``start_s`` until ``end_s``, per actual vehicle."""
    out: dict[int, list[_Slot]] = {sid: [] for sid in sysid_of.values()}
    period = plan.schedule_period_s
    k = 0
    while period > 0 and start_s + k * period < end_s:
        for i, s in enumerate(plan.sorties):
            t = start_s + s.takeoff_s + k * period
            if t < end_s:
                sm = missions[i]
                join = smap.grid.cell_to_latlon(plan.drones[s.slot - 1].loop[s.join_index])
                out[sysid_of[s.sysid]].append(_Slot(t, sm.mission, f"sortie {i} period {k}", i, join,
                                                    s.join_s - s.takeoff_s, sm.wait_s, sm.altitude_m))
        k += 1
    for slots in out.values():
        slots.sort(key=lambda sl: sl.takeoff_s)
    return out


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
        try:
            run = _Run(fleet, workers, say, stall_timeout_s, (home[0], home[1]), spec.layer_m,
                       max(radius, 0.5 * survey_map.grid.cell_size_m), plan.speed_m_s)
            run.pads = pads
            origin, end_s = run.begin(plan, survey_map, missions, {s: s for s in spec.sysids()},
                                      duration_s=hours * 3600.0)
            fail_at = None if fail is None else (fail[0], origin + fail[1])
            if fail_at is not None:
                fleet.fail(*fail_at)
            replanned = run.fly(end_s, fail_at, lambda remaining, airborne: _replan(
                plan, survey_map, replan, remaining, airborne, mission_options, say, end_s, run))
        finally:
            for w in workers.values():
                w.close()
        effective = run.effective or fleet.effective_speedup
    wall = time.monotonic() - wall0
    return flight_report(plan, survey_map, {sid: (w.samples, w.battery) for sid, w in workers.items()},
                         targets, radius, origin, end_s, fail, fail_at, replanned,
                         {sid: v.late_s for sid, v in run.vehicles.items()}, effective, wall)


class _Run:
    """The scheduler: sortie instances per vehicle, flown in sim time."""

    def __init__(self, fleet: Any, workers: Mapping[int, VehicleWorker], say: StatusFn, stall_s: float,
                 base: tuple[float, float], layer_m: float, radius_m: float, speed_m_s: float) -> None:
        self.fleet = fleet
        self.speed_m_s = speed_m_s
        self.speedup = float(fleet.speedup)
        self.effective = 0.0  # the largest speed-up the clock ran at between jobs
        self.radius_m = radius_m
        self.out_lead_s = 0.0
        self.joins = 0
        self.base = base
        self.layer_m = layer_m
        self.held_for_base = 0
        self.pads: dict[int, tuple[float, float]] = {}  # each vehicle's pad (lat, lon); none: the base
        self.vehicles = {sid: _Vehicle(w) for sid, w in workers.items()}
        self.say = say
        self.stall_s = stall_s
        self.lead_s = 0.0

    def begin(self, plan: FleetPlan, smap: SurveyMap, missions: list[SortieMission], sysid_of: Mapping[int, int], *,
              duration_s: float | None = None, end_s: float | None = None,
              in_air: frozenset[int] = frozenset()) -> tuple[float, float]:
        """Give every vehicle its first sortie's mission, then start the schedule; (its start, its end).

        Vehicles in ``in_air`` fly their first sortie's mission from where they are (uploaded in
        flight); other airborne vehicles return home; the rest get it uploaded on the ground.  The
        schedule starts one sim second after the last of these is done, so no first take-off is
        late for an upload.
        """
        first: dict[int, tuple[int, Mission]] = {}
        for i, s in sorted(enumerate(plan.sorties), key=lambda p: p[1].takeoff_s):
            first.setdefault(sysid_of[s.sysid], (i, missions[i].mission))
        for sid, v in self.vehicles.items():
            if v.phase == "down":
                continue
            self._wait_job(v)
            if sid in in_air and sid in first:
                v.job = v.worker.replace_in_air(first[sid][1])
            elif v.phase == "flying":
                from mavsurv.link.vehicle_commands import rtl

                v.job = v.worker.submit(rtl)
            elif sid in first:
                v.job = v.worker.upload(first[sid][1])
        self._pace()
        for v in self.vehicles.values():
            self._wait_job(v)
        origin = self.fleet.sim_time_s() + 1.0
        end = end_s if end_s is not None else origin + (duration_s or 0.0)
        inst = _instances(plan, smap, missions, origin, end, sysid_of)
        for sid, v in self.vehicles.items():
            if v.phase == "down":
                continue
            slots = inst.get(sid, [])
            v.queue = slots
            if sid in first and slots and slots[0].plan_index == first[sid][0]:
                v.current = slots.pop(0)
                if sid in in_air:
                    v.phase, v.flying_since_s = "flying", v.worker.sim_time_s
                elif v.phase != "flying":
                    v.phase = "ready"
        return origin, end

    def fly(self, end_s: float, fail: tuple[int, float] | None,
            on_loss: Callable[[list[int], list[int]], Any]) -> Any:
        """Run the schedule until ``end_s``; a loss calls ``on_loss(remaining, airborne)``, whose result is returned."""
        result = None
        last_t, last_wall = -1.0, time.monotonic()
        while True:
            now = self.fleet.sim_time_s()
            if now >= end_s:
                return result
            if now > last_t:
                last_t, last_wall = now, time.monotonic()
            elif time.monotonic() - last_wall > self.stall_s:
                raise LinkError(f"the emulated fleet's clock stopped at {now:.1f} s (sim)")
            if fail is not None and result is None and now >= fail[1]:
                v = self.vehicles[fail[0]]
                if v.worker.on_ground and v.worker.sim_time_s >= fail[1]:
                    self._wait_job(v)
                    v.phase, v.queue, v.current = "down", [], None
                    remaining = sorted(s for s, x in self.vehicles.items() if x.phase != "down")
                    airborne = [s for s in remaining if not self.vehicles[s].worker.on_ground]
                    self.say(f"vehicle {fail[0]} is down at {v.worker.sim_time_s:.1f} s (sim); re-planning "
                             f"for {len(remaining)} vehicles")
                    result = on_loss(remaining, airborne)
            for v in self.vehicles.values():
                self._step(v, now)
            self._pace()
            time.sleep(0.01)

    def _finish_job(self, v: _Vehicle) -> bool:
        """Whether the vehicle's job is done (raising its error)."""
        if v.job is None:
            return True
        if not v.job.done():
            return False
        exc = v.job.exception()
        v.job = None
        if exc is not None:
            if isinstance(exc, LinkError | InputError):
                raise LinkError(f"vehicle {v.worker.sysid}: {exc}") from exc
            raise exc
        return True

    def _wait_job(self, v: _Vehicle) -> None:
        self._pace()
        while not self._finish_job(v):
            time.sleep(0.01)
        self._pace()

    def _pace(self) -> None:
        """The clock at :data:`JOB_SPEEDUP` while any job runs, else at the requested speed-up."""
        busy = any(v.job is not None for v in self.vehicles.values())
        if not busy:
            self.effective = max(self.effective, float(self.fleet.effective_speedup))
        want = min(self.speedup, JOB_SPEEDUP) if busy else self.speedup
        if self.fleet.speedup != want:
            self.fleet.speedup = want

    def _step(self, v: _Vehicle, now: float) -> None:
        if v.phase == "down" or not self._finish_job(v):
            return
        w = v.worker
        if v.phase == "uploading":
            v.phase = "ready"
        elif v.phase == "starting":
            assert v.current is not None
            started = w.sim_time_s
            latency = max(0.0, started - v.flying_since_s)
            self.lead_s = 0.5 * self.lead_s + 0.5 * latency if v.started else latency
            v.late_s.append(max(0.0, started - v.current.takeoff_s))
            v.phase, v.started, v.flying_since_s, v.joined = "flying", v.started + 1, started, False
            self.say(f"vehicle {w.sysid} took off at {started:.1f} s (sim) for {v.current.label}, planned "
                     f"{v.current.takeoff_s:.1f} s")
        if v.phase == "flying":
            if not v.joined and v.current is not None:
                self._check_join(v)
            if w.on_ground and w.sim_time_s > v.flying_since_s + 1.0:
                v.phase, v.current = "idle", None
                self.say(f"vehicle {w.sysid} landed at {w.sim_time_s:.1f} s (sim), battery {w.battery_pct} %")
            return
        if v.phase == "idle" and v.queue and w.on_ground:
            v.current = v.queue.pop(0)
            v.job, v.phase = w.upload(v.current.mission), "uploading"
        elif v.phase == "ready" and v.current is not None and \
                now >= v.current.takeoff_s - self.lead_s - self.out_lead_s:
            pct = w.battery_pct
            if (pct is None or pct >= FULL_PCT) and self._base_clear(v):
                v.flying_since_s = now
                v.job, v.phase = w.start(len(v.current.mission.items)), "starting"

    def _check_join(self, v: _Vehicle) -> None:
        """At its join point on its layer: learn how late take-off-to-join runs against the plan.

        "At" is within half a cell or the acceptance radius (the autopilot cuts corners inside
        its acceptance radius, so a tighter circle can miss the first arrival).
        """
        assert v.current is not None
        t, lat, lon, _alt, rel = v.worker.samples[-1]
        if rel < v.current.cruise_m - 1.0 or horizontal_distance_m(lat, lon, *v.current.join_ll) > self.radius_m:
            return
        v.joined = True
        late = (t - v.flying_since_s) + v.current.wait_s - v.current.out_s
        self.out_lead_s = late if not self.joins else 0.5 * self.out_lead_s + 0.5 * late
        self.joins += 1

    def _base_clear(self, v: _Vehicle) -> bool:
        """Whether ``v`` may start its climb now: the planner's rule (:func:`.clearance.takeoff_clear`)."""
        assert v.current is not None
        climb = max((it.z for it in v.current.mission.items if it.command == MavCmd.NAV_TAKEOFF), default=0.0)
        pad = self.pads.get(v.worker.sysid, self.base)
        reach = self.speed_m_s * climb_window_s(climb)
        mine = route_ahead(v.current.mission, 0, pad)
        others = []
        for o in self.vehicles.values():
            if o is v or not o.worker.samples or o.phase == "down":
                continue
            _t, lat, lon, _alt, rel = o.worker.samples[-1]
            active = o.phase in ("starting", "flying") or rel > AIRBORNE_ALT_M
            here = local_xy(pad, (lat, lon))
            opad = local_xy(pad, self.pads.get(o.worker.sysid, self.base))
            branches = [[]] if o.current is None else route_ahead(o.current.mission, o.worker.mission_seq, pad)
            others.append(Neighbour(min(closest_ahead_m((0.0, 0.0), here, br, reach) for br in branches), rel, active,
                                    min(closest_ahead_m(opad, here, br, reach) for br in branches),
                                    min(closest_ahead_m(opad, (0.0, 0.0), br, reach) for br in mine)))
        clear = takeoff_clear(climb, self.layer_m, others)
        self.held_for_base += not clear
        return clear


def _replan(plan: FleetPlan, smap: SurveyMap, replan: ReplanFn | None, remaining: list[int],
            airborne: list[int], options: Any, say: StatusFn, end_s: float, run: _Run) -> dict[str, Any]:
    """Re-plan for the remaining vehicles and switch them to the new schedule (see the module text)."""
    assert replan is not None
    spec2 = one_vehicle_fewer(plan.spec)
    t0 = time.monotonic()
    plan2 = replan(spec2)
    wall = time.monotonic() - t0
    order = airborne + [s for s in remaining if s not in airborne]
    sysid_of = dict(zip(plan2.spec.sysids(), order, strict=True))
    if plan.pads:  # the vehicles stay on their pads: the new plan's sorties fly from them
        plan2 = replace(plan2, pads=tuple(plan.pad_of(sysid_of[k]) for k in plan2.spec.sysids()))
        plan2 = replace(plan2, sorties=clear_takeoffs(plan2, smap))
    missions2 = _missions(plan2, smap, options)
    t_first = min(s.takeoff_s for s in plan2.sorties)
    flies_first = {sysid_of[s.sysid] for s in plan2.sorties if s.takeoff_s <= t_first + 1e-6}
    in_air = frozenset(s for s in airborne if s in flies_first)
    origin, _end = run.begin(plan2, smap, missions2, sysid_of, end_s=end_s, in_air=in_air)
    say(f"re-planned in {wall:.2f} s (wall) by {plan2.solver}: worst weighted time lag "
        f"{plan2.worst_weighted_time_lag_s:.1f} s; new missions uploaded in flight to "
        f"{', '.join(map(str, sorted(in_air))) or 'none'}")
    return {"plan": plan2, "wall_s": wall, "start_s": origin, "sysid_of": sysid_of, "in_air": sorted(in_air)}
