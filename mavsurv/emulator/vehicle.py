"""The emulated vehicle on a UDP socket: a thin loop over the pure parts.

One background thread owns the socket, the simulated clock, the navigator and
the mission server.  It receives datagrams (through the optional fault line),
parses them with pymavlink's robust parser (garbage and bad CRCs are skipped,
never raised), dispatches them, steps the physics in fixed ``dt_s`` steps of
simulated time, sends due telemetry and the queued events.  Position telemetry
is sampled inside the step loop at its simulated-time instants; when its
real-time ceiling would be exceeded, the clock runs at the lower
:attr:`Emulator.effective_speedup` instead of thinning the samples.  Public methods
(:meth:`Emulator.snapshot`, :meth:`Emulator.mission`) read under a lock.
"""

from __future__ import annotations

import json
import logging
import select
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np

from mavsurv.emulator import protocol as proto
from mavsurv.emulator.battery import BatterySpec
from mavsurv.emulator.clock import SimClock
from mavsurv.emulator.commands import CommandHandler
from mavsurv.emulator.dynamics import Geo, Limits
from mavsurv.emulator.events import drain_events
from mavsurv.emulator.fault_modes import FaultModes, FaultyMissionServer
from mavsurv.emulator.handlers import Dispatcher
from mavsurv.emulator.hardened import HardenedDispatcher, reboot
from mavsurv.emulator.health import Health
from mavsurv.emulator.nav_state import FlightParams
from mavsurv.emulator.navigator import Navigator
from mavsurv.emulator.pacing import Pacing
from mavsurv.emulator.params import ParamProfile, Params
from mavsurv.emulator.radio import LinkProfile, lines
from mavsurv.emulator.readiness import Readiness
from mavsurv.emulator.sockets import bind_udp, receive
from mavsurv.emulator.state import VehicleState, check_arguments, vehicle_state, wait_for
from mavsurv.emulator.telemetry import Telemetry
from mavsurv.mission.items import MavFrame, MissionItem, deg_to_e7
from mavsurv.wire.dialect import mavlink

logger = logging.getLogger(__name__)

#: Default home: PX4 SITL's Zurich airfield.
DEFAULT_HOME = (47.397742, 8.545594, 488.0)
class Emulator(Pacing):
    """A point-mass autopilot speaking MAVLink 2 over UDP (compid 1, sysid ``sysid``).

    Use as a context manager; the UDP loop runs in a background thread::

        with Emulator(autopilot="ardupilot", speedup=100) as emu:
            conn = mavutil.mavlink_connection(f"udpout:{emu.address}")

    Args:
        autopilot: "px4" or "ardupilot" (modes, home slot, parameters).
        speedup: simulated seconds per real second (>= 0.1).
        home: (lat_deg, lon_deg, alt_m AMSL) of home / the takeoff point.
        host: address to bind (loopback by default).
        port: UDP port to bind (0 = ephemeral).
        loss, duplicate, reorder: probability a datagram is dropped, duplicated, or held back and
            overtaken (each direction, see ``fault_direction``).
        delay_s: latency added to every datagram.
        legacy_requests: request uploads with MISSION_REQUEST, as ArduPilot does.
        capacity: maximum items per plan type (NO_SPACE beyond).
        seed: seed of the fault-injection random generator.
        log_path: JSON-lines event log (appended, one line per event).
        remote: also send to this (host, port) from the start (``--udp``: SITL-style udpout).
        dt_s: physics step in simulated seconds.
        fault_direction: "both", "in" (received) or "out" (sent) datagrams get the faults.
        busy_s: answer uploads with NO_SPACE for this long after start (ArduPilot boot).
        prearm_s: refuse arming (TEMPORARILY_REJECTED) for this long after start, real seconds
            (SYS_STATUS pre-arm check unhealthy meanwhile; see :mod:`~mavsurv.emulator.readiness`).
        mission_settle_s: PX4: a new mission cannot be started for this long after its final ACK.
        udp_lock: send only to the first peer ever heard (None: PX4 with ``remote``, as PX4 SITL).
        limits: kinematic limits.
        flight: flight parameters (speed, acceptance radius, takeoff/RTL altitude).
        link: a radio link profile (:mod:`~mavsurv.emulator.radio`); replaces loss/duplicate/reorder/delay_s.
        faults: failing-vehicle modes (:mod:`~mavsurv.emulator.fault_modes`).
        signing_key: 32-byte MAVLink 2 signing key: unsigned/badly signed/replayed frames are rejected.
        sysid: the vehicle's MAVLink system id (1..255; several emulators need distinct ones).
        profile: the airframe it claims and its parameters (:class:`~mavsurv.emulator.params.ParamProfile`).
        battery: its battery (:mod:`~mavsurv.emulator.battery`); None: none modelled, SYS_STATUS says full.
    """

    def __init__(
        self,
        autopilot: str = "px4",
        speedup: float = 1.0,
        home: tuple[float, float, float] = DEFAULT_HOME,
        host: str = "127.0.0.1",
        port: int = 0,
        loss: float = 0.0,
        duplicate: float = 0.0,
        reorder: float = 0.0,
        delay_s: float = 0.0,
        legacy_requests: bool = False,
        capacity: int = 1000,
        seed: int = 0,
        log_path: str | Path | None = None,
        *,
        remote: tuple[str, int] | None = None,
        dt_s: float = 0.05,
        fault_direction: str = "both",
        busy_s: float = 0.0,
        prearm_s: float = 0.0,
        mission_settle_s: float = 0.0,
        udp_lock: bool | None = None,
        limits: Limits | None = None,
        flight: FlightParams | None = None,
        link: LinkProfile | None = None,
        faults: FaultModes | None = None,
        signing_key: bytes | None = None,
        sysid: int = 1,
        profile: ParamProfile | None = None,
        battery: BatterySpec | None = None,
    ) -> None:
        check_arguments(autopilot=autopilot, speedup=speedup, dt_s=dt_s, fault_direction=fault_direction,
                        home=home, port=port)
        if not 1 <= sysid <= 255:
            raise ValueError(f"sysid={sysid} not understood (1..255).")
        self.autopilot, self.sysid, self.host, self._req_port, self.remote = autopilot, sysid, host, port, remote
        self.speedup, self.dt_s = float(speedup), float(dt_s)
        self.log_path = Path(log_path) if log_path is not None else None
        self.geo = Geo(lat_deg=home[0], lon_deg=home[1], alt_m=home[2])
        self.nav = Navigator(flavour=autopilot, geo=self.geo, limits=limits or Limits(),
                             params=flight or FlightParams())
        self.faults = faults if faults is not None and faults.any else None
        self.signing_key = signing_key
        retry_s, retries = proto.VEHICLE_TIMERS[autopilot]
        server_args = {"capacity": capacity, "legacy_requests": legacy_requests, "home_slot": autopilot == "ardupilot",
                       "storage": autopilot, "retry_s": retry_s, "retries": retries}
        self.server = (FaultyMissionServer(self.faults, **server_args) if self.faults
                       else proto.MissionServer(**server_args))  # type: ignore[arg-type]
        self.server.set_home(MissionItem(seq=0, frame=MavFrame.GLOBAL, x=deg_to_e7(home[0]), y=deg_to_e7(home[1]),
                                         z=float(home[2])))
        self.nav.items = self.server.plan(0)
        self.commands = CommandHandler(self.nav)
        self.params = Params(self.nav, profile)
        self.telemetry = Telemetry(self.nav, self.speedup)
        self.telemetry.mav_type = self.params.profile.mav_type
        self.health = Health(battery)
        self.telemetry.set_battery(self.health.battery)
        rng = np.random.default_rng(seed)
        self.link = link if link is not None else LinkProfile(loss=loss, duplicate=duplicate, reorder=reorder,
                                                               latency_s=delay_s)
        self.faults_in, self.faults_out = lines(self.link, fault_direction, rng)
        self.muted_until_s = 0.0  # a reboot's silence
        self._busy_s = busy_s
        lock = autopilot == "px4" and remote is not None if udp_lock is None else udp_lock
        self.readiness = Readiness(autopilot, prearm_s, mission_settle_s, lock)
        self.telemetry.prearm_ok = self.readiness.prearm_ok
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sock: socket.socket | None = None
        self._log: IO[str] | None = None
        self._t0_real = 0.0
        self._wake: tuple[socket.socket, socket.socket] = ()  # type: ignore[assignment]  # set by start()
        #: The simulated clock (a fleet's vehicles share one: :mod:`~mavsurv.emulator.fleet`).
        self.clock = SimClock(self.dt_s, min(self.speedup, self.telemetry.max_speedup()))
        self.telemetry.speedup = self.clock.speedup
        self.errors = self.frames_in = self.frames_out = self.parse_errors = self.signature_rejects = 0
        self.dispatcher: Dispatcher | None = None
        self.log_sysid = False

    # ------------------------------------------------------------ lifecycle
    def __enter__(self) -> Emulator:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        """Open the log, bind the socket and start the loop thread.

        Raises:
            OSError: the log cannot be opened or the address cannot be bound
                (nothing is left open then).
        """
        if self._thread is not None:
            return
        sock = bind_udp(self.host, self._req_port)
        try:
            self.attach(sock, time.monotonic(), start_clock=True)
        except OSError:
            sock.close()
            raise
        self._stop.clear()
        self._wake = socket.socketpair()  # stop() writes to it: the loop's select returns at once
        self._thread = threading.Thread(target=self._run, name=f"emulator-{self.port}", daemon=True)
        self._thread.start()

    def attach(self, sock: socket.socket, now: float, *, start_clock: bool) -> None:
        """Serve on ``sock`` (bound, non-blocking; a fleet's shared one): open the log, set up the dispatcher.

        The caller runs the loop (:meth:`start`'s thread, or a fleet's); ``start_clock``: this vehicle
        owns its clock (a fleet starts its shared clock itself).

        Raises:
            OSError: the log cannot be opened.
        """
        log: IO[str] | None = None
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            log = self.log_path.open("a", encoding="utf-8")
        self._sock, self._log, self._t0_real = sock, log, now
        self.readiness.start(self._t0_real)
        if start_clock:
            self.clock.start(now)
        self.server.busy_until_s = self._t0_real + self._busy_s
        self.dispatcher = HardenedDispatcher(self, key=self.signing_key, modes=self.faults)
        if isinstance(self.server, FaultyMissionServer):
            self.server.on_reboot = lambda now_s: reboot(self, now_s)
        if self.remote is not None:
            self.dispatcher.add_peer(self.remote)
            self.dispatcher.keep.add(self.remote)
        self.log_event("start", autopilot=self.autopilot, address=self.address, speedup=self.speedup,
                       effective_speedup=self.effective_speedup)
        if self.effective_speedup < self.speedup:
            logger.info("speed-up %g limited to %g by the position telemetry ceiling",
                        self.speedup, self.effective_speedup)

    def stop(self) -> None:
        """Stop the loop thread and close the socket and log."""
        self._stop.set()
        if self._thread is not None:
            self._wake[1].send(b"\0")
            self._thread.join(timeout=5.0)
            self._thread = None
            for w in self._wake:
                w.close()
        if self._sock is not None:
            self._sock.close()
        self.detach()

    def detach(self) -> None:
        """Forget the socket (its owner closes it) and close the log."""
        self._sock = None
        if self._log is not None:
            self.log_event("stop", frames_in=self.frames_in, frames_out=self.frames_out, errors=self.errors,
                           parse_errors=self.parse_errors, signature_rejects=self.signature_rejects)
            self._log.close()
            self._log = None

    # --------------------------------------------------------------- queries
    @property
    def port(self) -> int:
        """The bound UDP port."""
        if self._sock is None:
            raise RuntimeError("emulator not started")
        return int(self._sock.getsockname()[1])

    @property
    def address(self) -> str:
        """``HOST:PORT`` (``[HOST]:PORT`` for IPv6) for clients (``udpout:`` + this)."""
        return f"[{self.host}]:{self.port}" if ":" in self.host else f"{self.host}:{self.port}"

    def mission(self, mission_type: int = 0) -> tuple[MissionItem, ...]:
        """The stored items of one plan type, as on the wire (ArduPilot: home at seq 0)."""
        with self._lock:
            return self.server.plan(mission_type)

    def snapshot(self) -> VehicleState:
        """A frozen, consistent view of the vehicle."""
        with self._lock:
            return vehicle_state(self.nav, self.geo, self.effective_speedup, errors=self.errors,
                                 parse_errors=self.parse_errors, signature_rejects=self.signature_rejects,
                                 battery=self.health.battery, failed=self.health.failed)

    def fail(self, at_sim_s: float) -> None:
        """Land at simulated time ``at_sim_s`` and stay down, as a failing drone (:mod:`~mavsurv.emulator.health`)."""
        with self._lock:
            self.health.fail(at_sim_s)

    def wait_until(self, predicate: Callable[[VehicleState], bool], timeout_s: float) -> VehicleState:
        """Poll :meth:`snapshot` until ``predicate`` holds; raise TimeoutError after ``timeout_s`` real s."""
        return wait_for(self.snapshot, predicate, timeout_s)

    @property
    def real_elapsed_s(self) -> float:
        """Real seconds since start."""
        return time.monotonic() - self._t0_real

    # --------------------------------------------------------------- logging
    def log_event(self, event: str, **data: Any) -> None:
        """Append one JSON line to the event log (if any)."""
        if self._log is None:
            return
        rec = {"t_real_s": round(self.real_elapsed_s, 4), "t_sim_s": round(self.nav.sim_time_s, 3), "event": event}
        if self.log_sysid:
            rec["sysid"] = self.sysid  # a fleet's vehicles share one log
        self._log.write(json.dumps(rec | data, default=str) + "\n")
        self._log.flush()

    # ------------------------------------------------------------------ send
    def send(self, msg: mavlink.MAVLink_message, addr: tuple[str, int] | None = None) -> None:
        """Queue ``msg`` to one peer, or to every peer when ``addr`` is None."""
        assert self.dispatcher is not None
        data, now = self.dispatcher.pack(msg), time.monotonic()
        if now < self.muted_until_s:
            return  # rebooting: nothing goes out
        for a in self.readiness.targets(addr, self.dispatcher.peers):
            self.faults_out.push(data, a, now)

    def flush(self, now: float) -> None:
        """Send the datagrams whose (simulated-link) time has come."""
        sock = self._sock
        if sock is None:
            return
        for data, addr in self.faults_out.pop_ready(now):
            try:
                sock.sendto(data, addr)  # type: ignore[call-overload]  # addr is a (host, port) tuple
                self.frames_out += 1
            except OSError:  # a peer that went away (ICMP unreachable on loopback): not our problem
                pass

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        sock = self._sock
        assert sock is not None and self.dispatcher is not None
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                self._iteration(sock, now)
            except Exception:  # the loop must survive anything; record it and go on
                self.errors += 1
                logger.exception("emulator loop error")
                self.log_event("error", detail="loop")
            wait = self.next_wake_s(now) - time.monotonic()
            if wait > 0:
                try:
                    select.select([sock, self._wake[0]], [], [], wait)
                except (OSError, ValueError):
                    return  # socket closed under us by stop()

    def _iteration(self, sock: socket.socket, now: float) -> None:
        for data, addr in receive(sock):
            self.faults_in.push(data, addr, now)
        self.process(now)
        self.flush(time.monotonic())

    def process(self, now: float, steps: int | None = None) -> None:
        """Handle what arrived, step the physics (``steps`` given: that many, a fleet's clock) and send."""
        assert self.dispatcher is not None
        with self._lock:
            self.dispatcher.prune(now)
            for data, addr in self.faults_in.pop_ready(now):
                if now < self.muted_until_s:
                    continue  # rebooting: nothing is heard
                self.frames_in += 1
                self.dispatcher.datagram(data, addr, now)  # type: ignore[arg-type]
            if steps is None:
                self._advance_sim(now)
            else:
                self.run_steps(steps)
            self.dispatcher.replies(self.server.tick(now))
            self.dispatcher.late_params(now)
            self.drain_events()
            self._send_telemetry(self.telemetry.due(now))

    def _send_telemetry(self, msg_ids: list[int]) -> None:
        """Build and send due telemetry; with nobody to hear it only the schedule moves on (rates kept)."""
        assert self.dispatcher is not None
        if msg_ids and self.readiness.targets(None, self.dispatcher.peers):
            for msg in filter(None, map(self.telemetry.build, msg_ids)):
                self.send(msg)

    def run_steps(self, n: int) -> None:
        """``n`` physics steps from the clock's ``steps`` on (the caller advances the clock)."""
        first = self.clock.steps
        for k in range(1, n + 1):
            self.nav.step(self.dt_s)
            self.nav.sim_time_s = (first + k) * self.dt_s  # no float drift
            if self.health.active:
                self.health.step(self.nav, self.dt_s)
            if self.nav.events:
                self.drain_events()
            # Position samples at their simulated instants, built from this very step's state.
            self._send_telemetry(self.telemetry.due_sim(self.nav.sim_time_s))

    def drain_events(self) -> None:
        """Send what the navigator queued: reached, current, state changes, status texts."""
        drain_events(self)

