"""A fleet's relief schedule on real vehicles, in wall-clock time: ``upload --fleet`` and ``watch --fleet``.

:func:`fly_live_fleet` connects one :class:`~mavsurv.flight.fleet_vehicle.VehicleWorker` per
system id (one address for all, as through a mesh radio, or one each), whose upload job is
:func:`mavsurv.link.fleet_upload.upload_checked` (numbered for the autopilot, the pre-flight checks
of ``upload``, upload, read-back compared), and runs the schedule with the one scheduler the
emulated flight uses (:class:`~mavsurv.flight.fleet_schedule.ScheduleRunner`) on a
:class:`WallClock` (wall time x ``time_scale``, for an emulator
running faster):

* ``upload --fleet``: every vehicle's first sortie is uploaded and verified; if one failed, none is
  started unless ``start_partial``; then the schedule runs for ``hours`` (each later sortie uploaded
  and verified once its vehicle is on the ground and disarmed, started at its take-off time, held
  while the base is not clear), and the command waits for the last sorties to land.
* ``watch --fleet`` (``watch_only``): nothing is uploaded until a vehicle is lost; the vehicles fly
  what they were given.

A vehicle whose connection, upload, read-back or start fails is out of the schedule (its later
sorties are skipped) and the others go on; so is one silent for :data:`SILENT_DROP_S` (its
HEARTBEAT stopped) when there is no re-plan.  A loss is one vehicle silent while others are heard
(all silent at once is this ground station's link or process stalling, not a loss; of several, the
longest silent goes first).  With ``replan`` (``--replan-on-loss``) a vehicle whose HEARTBEAT stops
for ``heartbeat_timeout_s`` wall seconds (or that never answers, when watching) re-plans the fleet
without it (:func:`~mavsurv.flight.fleet_replan.switch_to_replan`): the ones in
the air get their new sortie in flight, the grounded ones follow the new schedule, which runs for
``hours`` from the re-plan when watching, to the same end otherwise.  Ctrl-C stops the run
(``stopped``); the vehicles keep what they were given (nothing more is uploaded or started).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from mavsurv.errors import MavsurvError
from mavsurv.flight.fleet_replan import ReplanFn, switch_to_replan
from mavsurv.flight.fleet_schedule import ScheduleRunner, StatusFn
from mavsurv.flight.fleet_vehicle import VehicleWorker
from mavsurv.flight.fly import mission_acceptance_radius_m
from mavsurv.mission.fleet_missions import SortieMission, fleet_missions
from mavsurv.mission.items import Mission
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.survey.survey_map import SurveyMap

#: Without a re-plan, a vehicle silent this long (wall s) is dropped from the schedule and counted failed.
SILENT_DROP_S = 30.0


class WallClock:
    """Wall time since the clock was made, times ``time_scale`` (an emulator running faster)."""

    unit = ""

    def __init__(self, time_scale: float = 1.0) -> None:
        if not (math.isfinite(time_scale) and time_scale > 0):
            raise ValueError(f"time_scale={time_scale} not understood (> 0).")
        self.time_scale = float(time_scale)
        self._t0 = time.monotonic()

    def now_s(self) -> float:
        """Schedule seconds since the clock was made."""
        return (time.monotonic() - self._t0) * self.time_scale

    def vehicle_time_s(self, worker: VehicleWorker) -> float:
        """The clock now (a real vehicle's boot time is its own)."""
        return self.now_s()

    def pace(self, busy: bool) -> None:
        """Wall time runs on whatever the vehicles do."""

    def check(self, now_s: float) -> None:
        """Wall time never stops."""


@dataclass(slots=True, kw_only=True)
class LiveVehicle:
    """What happened to one vehicle: sorties uploaded (verified), started and landed, and its failure."""

    sysid: int
    address: str
    uploaded: int = 0
    started: int = 0
    landed: int = 0
    problem: str | None = None

    @property
    def failed(self) -> bool:
        """Whether this vehicle failed (connection, upload, read-back or start)."""
        return self.problem is not None

    def line(self) -> str:
        """``sysid 2 (udpout:...): ...``: one line for the summary."""
        head = f"sysid {self.sysid} (at {self.address})"
        if self.problem is not None:
            return f"{head}: {self.problem}"
        return f"{head}: {self.uploaded} sorties uploaded and verified, {self.started} started, {self.landed} landed"


@dataclass(slots=True, kw_only=True)
class LiveFleetResult:
    """A live run: per vehicle what happened, the re-plans, and whether Ctrl-C stopped it."""

    vehicles: list[LiveVehicle]
    replans: list[dict[str, Any]] = field(default_factory=list)
    stopped: bool = False
    started: bool = True
    end_s: float = 0.0

    @property
    def failed(self) -> list[LiveVehicle]:
        """The vehicles that failed."""
        return [v for v in self.vehicles if v.failed]


def fly_live_fleet(plan: FleetPlan, smap: SurveyMap, missions: list[SortieMission], addresses: Mapping[int, str], *,
                   hours: float, upload_fn: Callable[[Any, Mission, bool], Mission], time_scale: float = 1.0,
                   start_partial: bool = False, connect: Callable[[int, str], VehicleWorker] | None = None,
                   replan: ReplanFn | None = None, heartbeat_timeout_s: float = 5.0, max_replans: int | None = None,
                   watch_only: bool = False, say: StatusFn | None = None) -> LiveFleetResult:
    """Run ``plan``'s schedule on the vehicles at ``addresses`` (sysid -> ``HOST:PORT``); see the module text.

    Args:
        plan: the fleet plan.
        missions: its sorties' missions, in ``plan.sorties`` order.
        smap: the map it was planned over (join points, the re-plan).
        addresses: each vehicle's address.
        hours: schedule time to run (wall hours x ``time_scale``).
        upload_fn: the upload job (``link, mission, in_air -> mission held``).
        time_scale: schedule seconds per wall second.
        start_partial: start the vehicles holding their first sortie even when others failed.
        connect: open a vehicle's worker (default: :class:`VehicleWorker` with ``upload_fn``).
        replan: re-plan on a heartbeat loss (the reduced fleet -> its plan); None: no re-plan.
        heartbeat_timeout_s: silence that counts as a loss.
        max_replans: re-plan at most this often (a later loss is only reported).
        watch_only: upload nothing until a loss (``watch``).
        say: one line per event.
    """
    tell = say or (lambda _m: None)
    if not (math.isfinite(hours) and hours > 0):
        raise ValueError(f"hours={hours} not understood (> 0).")
    out = {sid: LiveVehicle(sysid=sid, address=a) for sid, a in sorted(addresses.items())}
    result = LiveFleetResult(vehicles=list(out.values()))

    def fail(sid: int, problem: str) -> None:
        out[sid].problem = problem
        tell(f"vehicle {sid} failed: {problem}; its later sorties are skipped")

    def default_connect(sid: int, address: str) -> VehicleWorker:
        return VehicleWorker(sid, address, connect_timeout_s=heartbeat_timeout_s if watch_only else 15.0,
                             upload_fn=upload_fn)

    open_worker = connect or default_connect
    workers: dict[int, VehicleWorker] = {}
    unheard: list[int] = []
    gone: dict[int, str] = {}
    clock = WallClock(time_scale)
    try:
        for sid, lv in out.items():
            try:
                workers[sid] = open_worker(sid, lv.address)
            except MavsurvError as exc:
                if watch_only and replan is not None:
                    unheard.append(sid)
                    tell(f"vehicle {sid}: no HEARTBEAT ({exc})")
                else:
                    lv.problem = f"{type(exc).__name__}: {exc}"
        m0 = missions[0].mission
        radius = max(mission_acceptance_radius_m(m.mission) for m in missions)
        run = ScheduleRunner(clock, workers, tell, (m0.home_lat_deg, m0.home_lon_deg), plan.spec.layer_m,
                             max(radius, 0.5 * smap.grid.cell_size_m), plan.speed_m_s, on_failure=fail)
        end = [math.inf]
        if watch_only:
            for v in run.vehicles.values():
                v.phase = "idle" if v.worker.on_ground else "flying"
        else:
            _origin, end[0] = run.begin(plan, smap, missions, {s.sysid: s.sysid for s in plan.sorties
                                                               if s.sysid in out}, duration_s=hours * 3600.0)
            if any(lv.failed for lv in out.values()) and not start_partial:
                result.started = False
                return result
        current = [plan]
        # without a re-plan a silent vehicle is only dropped (so that the run does not wait for it for ever)
        timeout_wall_s = heartbeat_timeout_s if replan is not None else max(SILENT_DROP_S, heartbeat_timeout_s)

        def lost(_now: float) -> int | None:
            if unheard:
                gone[unheard[0]] = f"lost: no HEARTBEAT within {heartbeat_timeout_s:g} s (wall) of connecting"
                return unheard.pop(0)
            alive = {sid: v.worker.silent_s for sid, v in run.vehicles.items() if v.phase not in ("down", "failed")}
            silent = [sid for sid, t in alive.items() if t > timeout_wall_s]
            if not silent or (len(silent) == len(alive) > 1):  # all at once: our link or this process stalled
                return None
            sid = max(silent, key=lambda k: alive[k])
            gone[sid] = f"lost: no HEARTBEAT for over {timeout_wall_s:g} s (wall)"
            return sid

        def on_loss(remaining: list[int], airborne: list[int]) -> Any:
            if replan is None or not remaining or (max_replans is not None and len(result.replans) >= max_replans):
                tell("no re-plan (not asked for, --max-replans reached, or nobody left); the others fly on")
                return None
            new_end = clock.now_s() + hours * 3600.0 if watch_only else end[0]
            try:
                done = switch_to_replan(run, current[0], smap, replan, remaining, airborne,
                                        lambda p: fleet_missions(p, smap), tell, new_end, battery_guard=True)
            except MavsurvError as exc:
                tell(f"re-plan failed: {exc}; the others fly on")
                return None
            current[0], end[0] = done["plan"], new_end
            result.replans.append(done)
            return done

        run.fly(end[0], lost, on_loss, until_landed=True, end_of=lambda: end[0])
        result.end_s = clock.now_s()
    except KeyboardInterrupt:
        result.stopped, result.end_s = True, clock.now_s()
    finally:
        for w in workers.values():
            w.close()
        if "run" in locals():
            for sid, v in run.vehicles.items():
                lv = out[sid]
                lv.uploaded, lv.started, lv.landed = v.uploaded, v.started, v.landed
                if v.problem is not None:
                    lv.problem = v.problem
        for sid, why in gone.items():
            out[sid].problem = out[sid].problem or why
    return result
