"""``upload --fleet DIR``: each vehicle's mission to its system id, verified, then started on the schedule.

A fleet directory is what ``plan --out DIR`` writes for a fleet (:mod:`mavsurv.mission.fleet_files`).
Each vehicle (system id) gets the mission of its **first** sortie of the schedule period
(:func:`~mavsurv.mission.fleet_missions.first_sorties`); the relief sorties that follow a battery swap
are later uploads (``NAME-d1-2.plan``, ...), not this one.

Per vehicle, in system-id order: connect to its sysid (one address shared by all, as through a mesh
radio, or one address per vehicle), number the mission for its autopilot (leaving out what it does not
keep, as ``upload`` does: ArduCopter's per-waypoint acceptance radius), run the same pre-flight
checks as ``upload`` (vehicle state, then the mission against its real home and parameters), upload,
and read it back (:meth:`VehicleLink.upload`).  A failure of one vehicle (no heartbeat, a NACK, a
read-back that differs, a failed check) is recorded against that vehicle and the others go on; a
vehicle is reported "verified" only after its read-back matched.

Starting: when every vehicle holds its mission, each is armed and started (AUTO / MISSION_START) at
its sortie's ``takeoff_s`` after the fleet's start (the moment the last upload finished), divided by
``time_scale`` (an emulator running faster).  If any vehicle failed, none is started unless
``start_partial`` (a fleet with a hole leaves a slot unflown and its relief broken).  A vehicle whose
start fails is reported as such; the ones started before it keep flying.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from mavsurv.errors import MavsurvError
from mavsurv.link.address import Address
from mavsurv.link.records import LinkParams
from mavsurv.mission.builder import convert_autopilot
from mavsurv.mission.fleet_files import FleetFile
from mavsurv.mission.fleet_missions import first_sorties
from mavsurv.mission.items import Mission
from mavsurv.mission.preflight import Limits, check_mission, check_vehicle_state, errors
from mavsurv.mission.storage import without_dropped

StatusFn = Callable[[str], None]


@dataclass(frozen=True, slots=True, kw_only=True)
class FleetJob:
    """One vehicle's part: its system id, the mission to upload and when to start it.

    Attributes:
        sysid: the vehicle's MAVLink system id.
        name: the mission's file stem (``NAME-d1``).
        mission: the mission (any numbering: it is renumbered for the vehicle).
        takeoff_s: the sortie's take-off, seconds after the fleet's start.
        address: where to reach it.
    """

    sysid: int
    name: str
    mission: Mission
    takeoff_s: float
    address: Address


@dataclass(slots=True, kw_only=True)
class VehicleResult:
    """What happened to one vehicle.

    Attributes:
        job: the vehicle's job.
        uploaded: its upload summary once verified (or acknowledged with ``verify`` off), else None.
        started_s: when it was started, schedule seconds after the fleet's start (wall time x ``time_scale``), or None.
        problem: what failed, one sentence, or None.
    """

    job: FleetJob
    uploaded: str | None = None
    started_s: float | None = None
    problem: str | None = None
    link: Any = field(default=None, repr=False)

    @property
    def failed(self) -> bool:
        """Whether this vehicle failed (upload, verify, checks or start)."""
        return self.problem is not None

    def line(self) -> str:
        """``sysid 2 (yard-d2 at udpout:...): ...``: one line for the report."""
        head = f"sysid {self.job.sysid} ({self.job.name} at {self.job.address})"
        if self.problem is not None:
            return f"{head}: {self.problem}"
        said = f"uploaded {self.uploaded}"
        if self.started_s is not None:
            said += f"; armed and started at +{self.started_s:.1f} s (schedule {self.job.takeoff_s:.1f} s)"
        return f"{head}: {said}"


def fleet_jobs(ff: FleetFile, addresses: Sequence[Address]) -> list[FleetJob]:
    """Each vehicle's first sortie and its mission file (read now), and its address.

    ``addresses``: one (every vehicle on it) or one per vehicle of the schedule, in sysid order.

    Raises:
        InputError: a wrong number of addresses, or a mission file that cannot be read.
    """
    from mavsurv.errors import InputError
    from mavsurv.mission import formats

    firsts = first_sorties(ff.plan)
    if not firsts:
        raise InputError(f"{ff.path}: the schedule has no sortie: nothing to upload")
    if len(addresses) not in (1, len(firsts)):
        raise InputError(f"{len(addresses)} addresses for {len(firsts)} vehicles (sysids "
                         f"{', '.join(map(str, firsts))}): give one (all on one link) or one per vehicle")
    jobs = []
    for k, (sysid, idx) in enumerate(firsts.items()):
        path = ff.mission_path(idx)
        mission = formats.read(path)
        s = ff.plan.sorties[idx]
        jobs.append(FleetJob(sysid=sysid, name=path.stem, mission=mission, takeoff_s=s.takeoff_s,
                             address=addresses[k if len(addresses) > 1 else 0]))
    return jobs


def _fail(res: VehicleResult, problem: str) -> None:
    res.problem = problem
    if res.link is not None:
        try:
            res.link.close()
        finally:
            res.link = None


class PreflightRefused(MavsurvError):
    """The mission or the vehicle failed a pre-flight check; nothing was uploaded."""


def upload_checked(link: Any, mission: Mission, *, limits: Limits, fence: bool = False, verify: bool = True,
                   force: bool = False) -> tuple[Mission, str]:
    """Number ``mission`` for the vehicle's autopilot, check it, upload it and read it back.

    Returns the mission as the vehicle holds it and the upload's summary.  The same steps as
    ``upload``: what the autopilot does not keep is not sent (ArduCopter: a waypoint's acceptance
    radius); the vehicle state, then the mission against its real home and parameters, are checked.

    Raises:
        PreflightRefused: a failed check (nothing uploaded).
        MavsurvError: a NACK, a silent vehicle, a read-back that differs.
    """
    from mavsurv.link.vehicle_facts import fetch_vehicle_facts

    flavour = link.autopilot
    mission = convert_autopilot(mission, flavour) if flavour in ("px4", "ardupilot") else mission
    mission = replace(mission, items=tuple(without_dropped(it, flavour) for it in mission.items))
    facts = fetch_vehicle_facts(link)
    bad = errors(check_vehicle_state(facts, "upload", force=force) + check_mission(mission, facts, limits))
    if bad:
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        raise PreflightRefused(f"pre-flight check failed: {bad[0].line()}{more}; nothing uploaded")
    up = link.upload(mission, fence=fence, verify=verify)
    return mission, f"{mission.autopilot} mission, {up.summary()}"


def _upload_one(res: VehicleResult, *, connect: Callable[[FleetJob], Any], limits: Limits, fence: bool,
                verify: bool, force: bool, keep: bool) -> None:
    """Connect, check, upload and verify one vehicle; failures go into ``res``."""
    job = res.job
    try:
        link = res.link = connect(job)
        mission, res.uploaded = upload_checked(link, job.mission, limits=limits, fence=fence, verify=verify,
                                               force=force)
        res.job = replace(job, mission=mission)
    except PreflightRefused as exc:
        _fail(res, str(exc))
        return
    except MavsurvError as exc:
        _fail(res, f"{type(exc).__name__}: {exc}")
        return
    if not keep:
        res.link.close()
        res.link = None


def _idle(results: Sequence[VehicleResult], until: float) -> None:
    """Keep every open link alive (our HEARTBEAT, their messages read) until ``until`` (monotonic)."""
    open_links = [r.link for r in results if r.link is not None]
    while (left := until - time.monotonic()) > 0:
        if not open_links:
            time.sleep(left)
            return
        for link in open_links:
            link.recv(["HEARTBEAT"], timeout_s=min(0.05, max(left, 0.0)))


def upload_fleet(jobs: Sequence[FleetJob], *, timeout_s: float = 15.0, params: LinkParams | None = None,
                 limits: Limits | None = None, fence: bool = False, verify: bool = True, start: bool = True,
                 start_partial: bool = False, time_scale: float = 1.0, ready_timeout_s: float = 120.0,
                 force: bool = False, signing_key: bytes | None = None, status: StatusFn | None = None,
                 connect: Callable[[FleetJob], Any] | None = None) -> list[VehicleResult]:
    """Upload, verify and (``start``) start every job; one :class:`VehicleResult` per job, in job order.

    Args:
        jobs: the vehicles (:func:`fleet_jobs`).
        timeout_s: wait this long for each vehicle's HEARTBEAT.
        params: protocol timeouts and retries.
        limits: pre-flight limits (default :class:`Limits`).
        fence: also upload each mission's fence and rally points.
        verify: read each mission back (off: success = the vehicle's final ACK).
        start: arm and start each vehicle at its take-off offset.
        start_partial: start the vehicles that hold their mission even when others failed.
        time_scale: divide the schedule's offsets by this (an emulator at ``--speedup``).
        ready_timeout_s: how long arming may be refused (vehicle not ready) before it fails.
        force: upload to an armed or flying vehicle.
        signing_key: sign with this MAVLink 2 key.
        status: progress lines.
        connect: how to open a vehicle's link (default: :meth:`VehicleLink.connect` to its sysid).
    """
    from mavsurv.link.vehicle_link import VehicleLink

    if not time_scale > 0:
        raise ValueError(f"time_scale={time_scale} not understood (> 0).")
    say = status or (lambda _m: None)

    def default_connect(job: FleetJob) -> Any:
        return VehicleLink.connect(job.address, timeout_s=timeout_s, params=params, target_sysid=job.sysid,
                                   signing_key=signing_key)

    open_link = connect or default_connect
    lim = limits or Limits()
    results = [VehicleResult(job=j) for j in jobs]
    try:
        for res in results:
            say(f"sysid {res.job.sysid}: uploading {res.job.name} via {res.job.address}")
            _upload_one(res, connect=open_link, limits=lim, fence=fence, verify=verify, force=force, keep=start)
        if not start:
            return results
        failed = [r for r in results if r.failed]
        if failed and not start_partial:
            who = ", ".join(str(r.job.sysid) for r in failed)
            for r in results:
                if not r.failed:
                    r.uploaded = f"{r.uploaded}; not started (sysid {who} failed; --start-partial starts the others)"
            return results
        _start_all(results, time_scale, ready_timeout_s, say)
        return results
    finally:
        for r in results:
            if r.link is not None:
                r.link.close()
                r.link = None


def _start_all(results: list[VehicleResult], time_scale: float, ready_timeout_s: float, say: StatusFn) -> None:
    """Arm and start each vehicle holding its mission at its take-off offset (scaled)."""
    t0 = time.monotonic()
    for res in sorted((r for r in results if not r.failed), key=lambda r: (r.job.takeoff_s, r.job.sysid)):
        at = t0 + res.job.takeoff_s / time_scale
        if at > time.monotonic() + 0.05:
            say(f"sysid {res.job.sysid}: starts at +{res.job.takeoff_s / time_scale:.1f} s")
        _idle(results, at)
        try:
            res.link.start(arm_timeout_s=ready_timeout_s, expect_items=len(res.job.mission.items),
                           status=lambda m, k=res.job.sysid: say(f"sysid {k}: {m}"))
            res.started_s = (time.monotonic() - t0) * time_scale  # on the schedule's clock
        except MavsurvError as exc:
            _fail(res, f"uploaded and verified, but the start failed: {type(exc).__name__}: {exc}")
