"""The fleet's relief schedule, run on vehicles over MAVLink: one runner for the emulated and the real fleet.

:class:`ScheduleRunner` flies a :class:`~mavsurv.planning.fleet.records.FleetPlan`'s sorties on
:class:`~mavsurv.flight.fleet_vehicle.VehicleWorker` s (one VehicleLink each), in the time of an
injected :class:`ScheduleClock`: the emulated fleet's simulated clock for ``fly --grid``
(:class:`mavsurv.flight.fleet_fly.FleetSimClock`), wall time x ``time_scale`` for real vehicles
(:class:`~mavsurv.flight.fleet_live.WallClock`: ``upload --fleet``, ``watch --fleet``):

* the schedule's sorties repeat every ``schedule_period_s``: sortie ``s`` of period ``k``
  takes off at ``s.takeoff_s + k * period`` (k = 0, 1, ...) until the schedule's end;
* a vehicle gets its next sortie's mission (uploaded and read back: the worker's upload job)
  once on the ground and disarmed (:attr:`VehicleWorker.on_ground`), and is started (arm,
  MISSION_START; refused unless it reports the items it was given) at its take-off time less the
  start latency measured so far, once the battery is swapped (>= :data:`FULL_PCT`) and its pad
  (``pads``, else the base) is clear by the planner's rule (:func:`~mavsurv.planning.fleet.clearance.takeoff_clear`,
  on telemetry and each mission from MISSION_CURRENT on); a start after its time counts as late;
* a vehicle's failed job (upload, verify, start) raises :class:`LinkError` (the emulated flight),
  or, given ``on_failure``, is told to it and that vehicle is out of the schedule (phase
  ``failed``: its later sorties are skipped) while the others go on;
* **a lost vehicle** (``lost(now)`` names it): the remaining vehicles are handed to
  ``on_loss(remaining, airborne)`` (:func:`mavsurv.flight.fleet_replan.switch_to_replan`: re-plan,
  then :meth:`begin` the new schedule: the vehicles in the air get their new sortie's mission in flight, uploaded then
  MISSION_START 0; the others follow the new schedule from the ground).

Events are said in one line each (``vehicle K: NAME period P uploaded and verified (N items) at T s``,
``vehicle K took off at T s for NAME period P, planned T0 s``, ``vehicle K landed at T s, battery P %``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any, Protocol

from mavsurv.errors import LinkError, MavsurvError
from mavsurv.flight.fleet_measure import AIRBORNE_ALT_M
from mavsurv.flight.fleet_vehicle import VehicleWorker, route_ahead
from mavsurv.flight.timelag import local_xy
from mavsurv.mission.fleet_missions import SortieMission
from mavsurv.mission.items import MavCmd, Mission
from mavsurv.planning.fleet.clearance import Neighbour, climb_window_s, closest_ahead_m, takeoff_clear
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.survey.grid import horizontal_distance_m
from mavsurv.survey.survey_map import SurveyMap

#: A start waits until the battery reports this much (a swapped pack).
FULL_PCT = 95.0
StatusFn = Callable[[str], None]
FailureFn = Callable[[int, str], None]


class ScheduleClock(Protocol):
    """The schedule's time: the emulated fleet's simulated clock, or wall time x a scale."""

    unit: str  # appended to the times said: " (sim)" or ""

    def now_s(self) -> float:
        """The schedule clock now."""

    def vehicle_time_s(self, worker: VehicleWorker) -> float:
        """The vehicle's latest telemetry time on the schedule clock."""

    def pace(self, busy: bool) -> None:
        """Told whether any vehicle's job (upload, start) runs (the emulated clock slows then)."""

    def check(self, now_s: float) -> None:
        """Raise :class:`LinkError` if the clock stopped."""


@dataclass(slots=True)
class Slot:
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
class ScheduledVehicle:
    """One vehicle's place in the schedule: its queue, phase and current job."""

    worker: VehicleWorker
    queue: list[Slot] = field(default_factory=list)
    phase: str = "idle"  # idle, uploading, ready, starting, flying, down (lost), failed
    job: Future[Any] | None = None
    current: Slot | None = None
    started: int = 0
    uploaded: int = 0
    landed: int = 0
    held_items: int = 0
    late_s: list[float] = field(default_factory=list)
    flying_since_s: float = 0.0
    joined: bool = True
    job_label: str = ""
    problem: str | None = None


def instances(plan: FleetPlan, smap: SurveyMap, missions: list[SortieMission], start_s: float, end_s: float,
              sysid_of: Mapping[int, int]) -> dict[int, list[Slot]]:
    """Every sortie of every period from ``start_s`` until ``end_s``, per actual vehicle."""
    out: dict[int, list[Slot]] = {sid: [] for sid in sysid_of.values()}
    period = plan.schedule_period_s
    k = 0
    while period > 0 and start_s + k * period < end_s:
        for i, s in enumerate(plan.sorties):
            t = start_s + s.takeoff_s + k * period
            if t < end_s:
                sm = missions[i]
                join = smap.grid.cell_to_latlon(plan.drones[s.slot - 1].loop[s.join_index])
                out[sysid_of[s.sysid]].append(Slot(t, sm.mission, f"{sm.name} period {k}", i, join,
                                                   s.join_s - s.takeoff_s, sm.wait_s, sm.altitude_m))
        k += 1
    for slots in out.values():
        slots.sort(key=lambda sl: sl.takeoff_s)
    return out


class ScheduleRunner:
    """The scheduler: sortie instances per vehicle, flown on the injected clock (see the module text)."""

    def __init__(self, clock: ScheduleClock, workers: Mapping[int, VehicleWorker], say: StatusFn,
                 base: tuple[float, float], layer_m: float, radius_m: float, speed_m_s: float, *,
                 on_failure: FailureFn | None = None) -> None:
        self.clock = clock
        self.speed_m_s = speed_m_s
        self.radius_m = radius_m
        self.out_lead_s = 0.0
        self.joins = 0
        self.base = base
        self.layer_m = layer_m
        self.held_for_base = 0
        self.pads: dict[int, tuple[float, float]] = {}  # each vehicle's pad (lat, lon); none: the base
        self.vehicles = {sid: ScheduledVehicle(w) for sid, w in workers.items()}
        self.say = say
        self.lead_s = 0.0
        self.on_failure = on_failure

    def _t(self, t_s: float) -> str:
        return f"{t_s:.1f} s{self.clock.unit}"

    def begin(self, plan: FleetPlan, smap: SurveyMap, missions: list[SortieMission], sysid_of: Mapping[int, int], *,
              duration_s: float | None = None, end_s: float | None = None,
              in_air: frozenset[int] = frozenset()) -> tuple[float, float]:
        """Give every vehicle its first sortie's mission, then start the schedule; (its start, its end).

        Vehicles in ``in_air`` fly their first sortie's mission from where they are (uploaded in
        flight); other airborne vehicles return home; the rest get it uploaded on the ground.  The
        schedule starts one clock second after the last of these is done, so no first take-off is
        late for an upload.
        """
        first: dict[int, tuple[int, Mission]] = {}
        for i, s in sorted(enumerate(plan.sorties), key=lambda p: p[1].takeoff_s):
            first.setdefault(sysid_of[s.sysid], (i, missions[i].mission))
        names = {sid: f"{missions[i].name} period 0" for sid, (i, _m) in first.items()}
        pending: dict[int, str] = {}
        for sid, v in self.vehicles.items():
            if v.phase in ("down", "failed"):
                continue
            self._wait_job(v)
            if v.phase in ("down", "failed"):
                continue
            if v.phase == "starting":  # its start went through: it is flying its old sortie
                v.phase, v.started = "flying", v.started + 1
            if sid in in_air and sid in first:
                v.job = v.worker.replace_in_air(first[sid][1])
                v.current = None
                pending[sid] = f"{names[sid]} uploaded and verified in flight"
            elif v.phase == "flying":
                from mavsurv.link.vehicle_commands import rtl

                v.job = v.worker.submit(rtl)
            elif sid in first:
                v.job = v.worker.upload(first[sid][1])
                v.current = None
                pending[sid] = f"{names[sid]} uploaded and verified"
            if sid in pending:  # a failure of this job is told as the upload's
                v.job_label = names[sid]
                v.phase = "uploading" if sid not in in_air else "starting-in-air"
        for sid, v in self.vehicles.items():
            self._wait_job(v)
            if sid in pending and v.phase not in ("down", "failed"):
                v.uploaded += 1
                self.say(f"vehicle {sid}: {pending[sid]} ({v.held_items} items) at {self._t(self.clock.now_s())}")
        origin = self.clock.now_s() + 1.0
        end = end_s if end_s is not None else origin + (duration_s or 0.0)
        inst = instances(plan, smap, missions, origin, end, sysid_of)
        for sid, v in self.vehicles.items():
            if v.phase in ("down", "failed"):
                continue
            slots = inst.get(sid, [])
            v.queue = slots
            if sid in first and slots and slots[0].plan_index == first[sid][0]:
                v.current = slots.pop(0)
                if sid in in_air:
                    v.phase, v.flying_since_s = "flying", self.clock.vehicle_time_s(v.worker)
                    v.started += 1
                    self.say(f"vehicle {sid}: {v.current.label} started in flight at {self._t(self.clock.now_s())}")
                elif v.phase != "flying":
                    v.phase = "ready"
            elif v.phase in ("uploading", "starting-in-air"):
                v.phase = "idle" if v.worker.on_ground else "flying"
        return origin, end

    def fly(self, end_s: float, lost: Callable[[float], int | None] | None,
            on_loss: Callable[[list[int], list[int]], Any], *, until_landed: bool = False,
            end_of: Callable[[], float] | None = None) -> Any:
        """Run the schedule until ``end_s`` (or ``end_of()``, read each turn); a loss calls ``on_loss``.

        ``lost(now)`` names a vehicle lost at that moment (or None); ``on_loss(remaining, airborne)``'s
        last result is returned.  ``until_landed``: after the end, no new sortie starts, and the run
        goes on until every vehicle is on the ground with nothing more to fly (or none is left).
        """
        result = None
        while True:
            now = self.clock.now_s()
            end = end_of() if end_of is not None else end_s
            if until_landed and all(v.phase in ("down", "failed") for v in self.vehicles.values()):
                return result  # nobody left to fly
            if now >= end:
                if not until_landed:
                    return result
                for v in self.vehicles.values():  # no sortie starts after the end
                    v.queue = []
                    if v.phase == "ready" and v.job is None:
                        v.phase, v.current = "idle", None
                if all(self._finished(v) for v in self.vehicles.values()):
                    return result
            self.clock.check(now)
            gone = lost(now) if lost is not None else None
            if gone is not None:
                gv = self.vehicles.get(gone)  # None: it never answered
                if gv is not None:
                    if gv.worker.silent_s < 1.0:  # still heard: let its job end
                        self._wait_job(gv)
                    gv.phase, gv.queue, gv.current, gv.job = "down", [], None, None
                remaining = sorted(s for s, x in self.vehicles.items() if x.phase not in ("down", "failed"))
                airborne = [s for s in remaining if not self.vehicles[s].worker.on_ground]
                at = self.clock.vehicle_time_s(gv.worker) if gv is not None else now
                self.say(f"vehicle {gone} is lost at {self._t(at)}; re-planning for {len(remaining)} vehicles")
                result = on_loss(remaining, airborne)
            for v in self.vehicles.values():
                self._step(v, now if now < end else math.inf)
            self.clock.pace(self._busy())
            time.sleep(0.01)

    @staticmethod
    def _finished(v: ScheduledVehicle) -> bool:
        return v.phase in ("down", "failed") or (v.phase == "idle" and not v.queue and v.job is None)

    def _busy(self) -> bool:
        return any(v.job is not None for v in self.vehicles.values())

    def _finish_job(self, v: ScheduledVehicle) -> bool:
        """Whether the vehicle's job is done (raising its error, or telling ``on_failure``)."""
        if v.job is None:
            return True
        if not v.job.done():
            return False
        job, v.job = v.job, None
        exc = job.exception()
        if exc is None:
            res = job.result()
            if isinstance(res, Mission):
                v.held_items = len(res.items)
            return True
        if not isinstance(exc, MavsurvError):
            raise exc
        if self.on_failure is None:
            raise LinkError(f"vehicle {v.worker.sysid}: {exc}") from exc
        what = v.job_label or "its sortie"
        step = {"starting": "uploaded and verified, but the start failed"}.get(v.phase, "upload failed")
        v.problem = f"{what}: {step}: {type(exc).__name__}: {exc}"
        v.phase, v.queue, v.current = "failed", [], None
        self.on_failure(v.worker.sysid, v.problem)
        return False

    def _wait_job(self, v: ScheduledVehicle) -> None:
        self.clock.pace(self._busy())
        while v.job is not None and not self._finish_job(v):
            time.sleep(0.01)
        self.clock.pace(self._busy())

    def _step(self, v: ScheduledVehicle, now: float) -> None:
        if v.phase in ("down", "failed") or not self._finish_job(v):
            return
        w = v.worker
        if v.phase == "uploading":
            assert v.current is not None
            v.phase, v.uploaded = "ready", v.uploaded + 1
            self.say(f"vehicle {w.sysid}: {v.current.label} uploaded and verified ({v.held_items} items) at "
                     f"{self._t(self.clock.now_s())}")
        elif v.phase == "starting":
            assert v.current is not None
            started = self.clock.vehicle_time_s(w)
            latency = max(0.0, started - v.flying_since_s)
            self.lead_s = 0.5 * self.lead_s + 0.5 * latency if v.started else latency
            v.late_s.append(max(0.0, started - v.current.takeoff_s))
            v.phase, v.started, v.flying_since_s, v.joined = "flying", v.started + 1, started, False
            self.say(f"vehicle {w.sysid} took off at {self._t(started)} for {v.current.label}, planned "
                     f"{self._t(v.current.takeoff_s)}")
        if v.phase == "flying":
            if not v.joined and v.current is not None:
                self._check_join(v)
            if w.on_ground and self.clock.vehicle_time_s(w) > v.flying_since_s + 1.0:
                v.phase, v.current, v.landed = "idle", None, v.landed + 1
                self.say(f"vehicle {w.sysid} landed at {self._t(self.clock.vehicle_time_s(w))}, battery "
                         f"{w.battery_pct} %")
            return
        if v.phase == "idle" and v.queue and w.on_ground:
            v.current = v.queue.pop(0)
            v.job, v.phase, v.job_label = w.upload(v.current.mission), "uploading", v.current.label
        elif v.phase == "ready" and v.current is not None and math.isfinite(now) and \
                now >= v.current.takeoff_s - self.lead_s - self.out_lead_s:
            pct = w.battery_pct
            if (pct is None or pct >= FULL_PCT) and self._base_clear(v):
                v.flying_since_s = now
                v.job, v.phase = w.start(v.held_items or len(v.current.mission.items)), "starting"
                v.job_label = v.current.label

    def _check_join(self, v: ScheduledVehicle) -> None:
        """At its join point on its layer: learn how late take-off-to-join runs against the plan.

        "At" is within half a cell or the acceptance radius (the autopilot cuts corners inside
        its acceptance radius, so a tighter circle can miss the first arrival).
        """
        assert v.current is not None
        _t, lat, lon, _alt, rel = v.worker.samples[-1]
        t = self.clock.vehicle_time_s(v.worker)
        if rel < v.current.cruise_m - 1.0 or horizontal_distance_m(lat, lon, *v.current.join_ll) > self.radius_m:
            return
        v.joined = True
        late = (t - v.flying_since_s) + v.current.wait_s - v.current.out_s
        self.out_lead_s = late if not self.joins else 0.5 * self.out_lead_s + 0.5 * late
        self.joins += 1

    def _base_clear(self, v: ScheduledVehicle) -> bool:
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
