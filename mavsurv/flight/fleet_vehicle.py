"""One fleet vehicle's ground-station side: its own VehicleLink in its own thread, recording its track.

:class:`VehicleWorker` connects a :class:`~mavsurv.link.vehicle_link.VehicleLink` to one
system id (``target_sysid``; on a shared mesh port the other vehicles' messages are
dropped by the link), keeps pumping its messages in a thread, and runs the jobs the fleet
scheduler submits (upload, start, restart in the air) in that same thread, so that the
link is only ever used by one thread and its telemetry is read during an upload too.

Recorded, in the fleet's simulated clock (``time_boot_ms`` of GLOBAL_POSITION_INT, which
the emulated fleet stamps from its one shared clock):

* ``samples``: (t_s, lat_deg, lon_deg, alt_m AMSL, rel_alt_m) per GLOBAL_POSITION_INT;
* ``battery``: (t_s, remaining %) per SYS_STATUS / BATTERY_STATUS, timed by the last
  position sample (those messages carry no time stamp).

On the ground (:attr:`VehicleWorker.on_ground`) means: disarmed (HEARTBEAT), EXTENDED_SYS_STATE
not saying in the air (where the vehicle sends it: PX4 and ArduPilot do), and the last position
within :data:`~mavsurv.flight.fleet_measure.AIRBORNE_ALT_M` of home.  ``silent_s`` is the wall
time since its last HEARTBEAT (a lost vehicle).  The upload job is ``upload_fn(link, mission,
in_air)`` (default: upload and read back; ``upload --fleet`` gives one that numbers the mission for
the autopilot and runs the pre-flight checks first, :func:`mavsurv.link.fleet_upload.upload_checked`)
and returns the mission as the vehicle holds it.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, TypeVar

from mavsurv.errors import LinkError
from mavsurv.flight.fleet_measure import AIRBORNE_ALT_M, BatterySample, FleetSample
from mavsurv.flight.timelag import local_xy
from mavsurv.link import LinkParams, VehicleLink
from mavsurv.mission.items import MavCmd, Mission
from mavsurv.wire.dialect import mavlink

T = TypeVar("T")
UploadFn = Callable[[VehicleLink, Mission, bool], Mission]
#: EXTENDED_SYS_STATE.landed_state values that say the vehicle is off the ground.
_IN_AIR_STATES = frozenset({mavlink.MAV_LANDED_STATE_IN_AIR, mavlink.MAV_LANDED_STATE_TAKEOFF,
                            mavlink.MAV_LANDED_STATE_LANDING})


def plain_upload(link: VehicleLink, mission: Mission, in_air: bool) -> Mission:
    """Upload ``mission`` as it is and read it back (the emulated flight's upload)."""
    link.upload(mission, fence=False, verify=True)
    return mission


class VehicleWorker:
    """A vehicle of the fleet, seen from the ground station (see the module text).

    Args:
        sysid: the vehicle's system id.
        address: ``HOST:PORT`` where it listens (the shared port, or its own).
        connect_timeout_s: how long to wait for its first HEARTBEAT.
        signing_key: MAVLink 2 signing key, if the vehicles sign.
        params: the link's protocol timeouts and retries.
        upload_fn: the upload job (see the module text).
    """

    def __init__(self, sysid: int, address: str, *, connect_timeout_s: float = 30.0,
                 signing_key: bytes | None = None, params: LinkParams | None = None,
                 upload_fn: UploadFn = plain_upload) -> None:
        self.sysid = sysid
        self.address = address
        self.samples: list[FleetSample] = []
        self.mission_seq = 0  # MISSION_CURRENT's seq: the item the vehicle flies to
        self.battery: list[BatterySample] = []
        self.landed_state: int | None = None
        self._upload_fn = upload_fn
        self._jobs: queue.Queue[tuple[Callable[[VehicleLink], Any], Future[Any]] | None] = queue.Queue()
        self._link = VehicleLink.connect(f"udpout:{address}", timeout_s=connect_timeout_s,
                                         params=params or LinkParams(), target_sysid=sysid, signing_key=signing_key)
        self._heard = time.monotonic()
        self._link.add_listener(self._listen)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"fleet-gcs-{sysid}", daemon=True)
        self._thread.start()

    # ----------------------------------------------------------------- state
    @property
    def armed(self) -> bool:
        """Armed, as its last HEARTBEAT said."""
        return bool(self._link.armed)

    @property
    def rel_alt_m(self) -> float:
        """Height above home of the last position sample (0 before any)."""
        return self.samples[-1][4] if self.samples else 0.0

    @property
    def on_ground(self) -> bool:
        """Disarmed, not in the air by EXTENDED_SYS_STATE (where sent), the last position on the ground."""
        return not self.armed and self.landed_state not in _IN_AIR_STATES and self.rel_alt_m <= AIRBORNE_ALT_M

    @property
    def silent_s(self) -> float:
        """Wall seconds since its last HEARTBEAT (or since connecting)."""
        return time.monotonic() - self._heard

    @property
    def battery_pct(self) -> float | None:
        """The last reported remaining charge (None before any report)."""
        return self.battery[-1][1] if self.battery else None

    @property
    def sim_time_s(self) -> float:
        """The time of the last position sample (NaN before any)."""
        return self.samples[-1][0] if self.samples else math.nan

    def _listen(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self._heard = time.monotonic()
        elif kind == "EXTENDED_SYS_STATE":
            self.landed_state = int(msg.landed_state)
        elif kind == "GLOBAL_POSITION_INT":
            self.samples.append((msg.time_boot_ms / 1000.0, msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0,
                                 msg.relative_alt / 1000.0))
        elif kind == "MISSION_CURRENT":
            self.mission_seq = int(msg.seq)
        elif kind in ("SYS_STATUS", "BATTERY_STATUS") and msg.battery_remaining >= 0 and self.samples:
            self.battery.append((self.samples[-1][0], float(msg.battery_remaining)))

    # ------------------------------------------------------------------ jobs
    def submit(self, job: Callable[[VehicleLink], T]) -> Future[T]:
        """Run ``job(link)`` in the vehicle's thread; its result or exception lands in the future."""
        fut: Future[T] = Future()
        self._jobs.put((job, fut))
        return fut

    def upload(self, mission: Mission) -> Future[Mission]:
        """Upload and verify a mission (not started); the future holds the mission as the vehicle holds it."""
        return self.submit(lambda link: self._upload_fn(link, mission, False))

    def start(self, n_items: int) -> Future[None]:
        """Arm and start the uploaded mission (refused if the vehicle no longer holds ``n_items`` items)."""
        return self.submit(lambda link: link.start(arm_timeout_s=30.0, expect_items=n_items))

    def replace_in_air(self, mission: Mission) -> Future[Mission]:
        """Upload a new mission to a flying vehicle and fly it from its first item (MISSION_START 0).

        PX4 numbering: item 0 is the sortie's NAV_TAKEOFF, which in the air only sets the
        altitude of the vehicle's (new) layer before the first waypoint.
        """
        def job(link: VehicleLink) -> Mission:
            held = self._upload_fn(link, mission, True)
            res = link.command(MavCmd.MISSION_START, [0.0, float(len(held.items) - 1)])
            if res != mavlink.MAV_RESULT_ACCEPTED:
                raise LinkError(f"vehicle {self.sysid}: MISSION_START of the re-planned mission refused ({res})")
            return held
        return self.submit(job)

    def _run(self) -> None:
        link = self._link
        while not self._stop.is_set():
            try:
                item = self._jobs.get_nowait()
            except queue.Empty:
                item = None
            if item is not None:
                job, fut = item
                if fut.set_running_or_notify_cancel():
                    try:
                        fut.set_result(job(link))
                    except BaseException as exc:  # handed to the scheduler through the future
                        fut.set_exception(exc)
                continue
            try:
                link.recv(None, timeout_s=0.02)
            except (OSError, LinkError):
                if self._stop.is_set():
                    return

    def close(self) -> None:
        """Stop the thread (a running job finishes first) and close the link."""
        self._stop.set()
        self._thread.join(timeout=30.0)
        while True:
            try:
                item = self._jobs.get_nowait()
            except queue.Empty:
                break
            if item is not None:
                item[1].cancel()
        self._link.close()


NAV_POSITIONS = (MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND)


def route_ahead(mission: Mission, seq: int, origin: tuple[float, float]) -> list[list[tuple[float, float]]]:
    """A vehicle's route ahead from item ``seq`` (MISSION_CURRENT) as (east, north) metres from ``origin``.

    One branch in item order (the loop's DO_JUMP not taken) and, when a DO_JUMP lies ahead, one
    that takes it (the loop block once more): the ground station does not know which repeat the
    vehicle flies, so the take-off clearance (:mod:`mavsurv.planning.fleet.clearance`) looks down both.
    """
    def xy(i: int) -> tuple[float, float]:
        it = mission.items[i]
        return local_xy(origin, (it.lat_deg, it.lon_deg))

    items = mission.items
    straight = [xy(i) for i in range(seq, len(items)) if items[i].command in NAV_POSITIONS]
    jumps = [i for i in range(seq, len(items)) if items[i].command == MavCmd.DO_JUMP]
    if not jumps:
        return [straight]
    j = jumps[0]
    target = int(items[j].param1)
    block = [xy(i) for i in range(target, j) if items[i].command in NAV_POSITIONS]
    before = [xy(i) for i in range(seq, j) if items[i].command in NAV_POSITIONS]
    return [straight, before + block]
