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
from mavsurv.emulator.commands import CommandHandler
from mavsurv.emulator.dynamics import Geo, Limits
from mavsurv.emulator.events import drain_events
from mavsurv.emulator.fault_modes import FaultModes, FaultyMissionServer
from mavsurv.emulator.handlers import Dispatcher
from mavsurv.emulator.hardened import HardenedDispatcher, reboot
from mavsurv.emulator.nav_state import FlightParams
from mavsurv.emulator.navigator import Navigator
from mavsurv.emulator.params import ParamProfile, Params
from mavsurv.emulator.radio import LinkProfile, lines
from mavsurv.emulator.readiness import Readiness
from mavsurv.emulator.state import VehicleState, check_arguments, vehicle_state
from mavsurv.emulator.telemetry import Telemetry
from mavsurv.mission.items import MavFrame, MissionItem, deg_to_e7
from mavsurv.wire.dialect import mavlink

logger = logging.getLogger(__name__)

#: Default home: PX4 SITL's Zurich airfield.
DEFAULT_HOME = (47.397742, 8.545594, 488.0)
_MAX_STEPS_PER_LOOP = 4000
#: Most position messages sent in one burst: more would overrun a client's UDP receive buffer.
_MAX_POSITION_BURST = 200
#: Position messages per wake-up at full rate: the loop wakes often enough to keep bursts this small.
_POSITION_PER_WAKE = 16
#: Longest sleep flying (events go out this promptly) and :attr:`Emulator.idle` (then only telemetry
#: deadlines, held datagrams and arriving datagrams wake the loop); shortest sleep.
_ACTIVE_WAIT_S, _IDLE_WAIT_S, _MIN_WAIT_S = 0.01, 1.0, 0.001


class Emulator:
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
        self._t0_real, self._steps = 0.0, 0
        self._wake: tuple[socket.socket, socket.socket] = ()  # type: ignore[assignment]  # set by start()
        # The simulated clock: target sim time = _clock_sim_s + (now - _clock_real_s) * effective_speedup.
        self._clock_real_s = self._clock_sim_s = 0.0
        self.effective_speedup = min(self.speedup, self.telemetry.max_speedup())
        self.telemetry.speedup = self.effective_speedup
        self.errors = self.frames_in = self.frames_out = self.parse_errors = self.signature_rejects = 0
        self.dispatcher: Dispatcher | None = None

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
        log: IO[str] | None = None
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            log = self.log_path.open("a", encoding="utf-8")
        sock = socket.socket(socket.AF_INET6 if ":" in self.host else socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((self.host, self._req_port))
        except OSError:
            sock.close()
            if log is not None:
                log.close()
            raise
        sock.setblocking(False)
        self._sock, self._log, self._t0_real = sock, log, time.monotonic()
        self.readiness.start(self._t0_real)
        self._clock_real_s = self._t0_real
        self._clock_sim_s = self._steps * self.dt_s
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
        self._stop.clear()
        self._wake = socket.socketpair()  # stop() writes to it: the loop's select returns at once
        self._thread = threading.Thread(target=self._run, name=f"emulator-{self.port}", daemon=True)
        self._thread.start()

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
            self._sock = None
        if self._log is not None:
            self.log_event("stop", frames_in=self.frames_in, frames_out=self.frames_out, errors=self.errors,
                           parse_errors=self.parse_errors, signature_rejects=self.signature_rejects)
            self._log.close()
            self._log = None

    def serve_forever(self) -> None:
        """Run until :meth:`stop` is called from another thread (or Ctrl-C in the caller)."""
        self.start()
        try:
            while not self._stop.wait(0.2):
                pass
        finally:
            self.stop()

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
                                 parse_errors=self.parse_errors, signature_rejects=self.signature_rejects)

    def wait_until(self, predicate: Callable[[VehicleState], bool], timeout_s: float) -> VehicleState:
        """Poll :meth:`snapshot` until ``predicate`` holds; raise TimeoutError after ``timeout_s`` real s."""
        deadline = time.monotonic() + timeout_s
        while not predicate(s := self.snapshot()):
            if time.monotonic() > deadline:
                raise TimeoutError(f"condition not met within {timeout_s} s; last state {s}")
            time.sleep(0.01)
        return s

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

    def _flush(self, now: float) -> None:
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

    @property
    def idle(self) -> bool:
        """Landed, disarmed, no upload under way and no fault modes: nothing happens between deadlines."""
        return not self.nav.armed and self.nav.landed and not self.server.uploading and self.faults is None

    def next_wake_s(self, now: float) -> float:
        """Real time the loop must wake: next real-time message, position sample or held datagram."""
        pos_hz = self.telemetry.position_real_hz()
        cap = max(_MIN_WAIT_S, min(_ACTIVE_WAIT_S, _POSITION_PER_WAKE / pos_hz)) if pos_hz > 0 else _ACTIVE_WAIT_S
        pos_s = self.telemetry.next_position_real_s(self._clock_real_s, self._clock_sim_s, self.dt_s, self._steps)
        return min(self.telemetry.next_due_s(), pos_s, self.faults_in.next_release_s(), self.params.next_due_s(),
                   self.faults_out.next_release_s(), now + (_IDLE_WAIT_S if self.idle else cap))

    def _iteration(self, sock: socket.socket, now: float) -> None:
        assert self.dispatcher is not None
        for _ in range(512):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except (ConnectionRefusedError, ConnectionResetError):
                continue  # an ICMP "port unreachable" from a peer that went away; more may wait
            except OSError:
                break
            self.faults_in.push(data, addr, now)
        with self._lock:
            self.dispatcher.prune(now)
            for data, addr in self.faults_in.pop_ready(now):
                if now < self.muted_until_s:
                    continue  # rebooting: nothing is heard
                self.frames_in += 1
                self.dispatcher.datagram(data, addr, now)  # type: ignore[arg-type]
            self._advance_sim(now)
            self.dispatcher.replies(self.server.tick(now))
            self.dispatcher.late_params(now)
            self.drain_events()
            self._send_telemetry(self.telemetry.due(now))
        self._flush(time.monotonic())

    def _send_telemetry(self, msg_ids: list[int]) -> None:
        """Build and send due telemetry; with nobody to hear it only the schedule moves on (rates kept)."""
        assert self.dispatcher is not None
        if msg_ids and self.readiness.targets(None, self.dispatcher.peers):
            for msg in filter(None, map(self.telemetry.build, msg_ids)):
                self.send(msg)

    def _update_speedup(self, now: float) -> None:
        """Follow the position streams' ceiling (a client may change their rates): rebase the clock."""
        eff = min(self.speedup, self.telemetry.max_speedup())
        if eff == self.effective_speedup:
            return
        self._clock_sim_s += (now - self._clock_real_s) * self.effective_speedup
        self._clock_real_s = now
        self.effective_speedup = eff
        self.telemetry.speedup = eff
        self.log_event("speedup", requested=self.speedup, effective=eff)

    def _advance_sim(self, now: float) -> None:
        self._update_speedup(now)
        target_s = self._clock_sim_s + (now - self._clock_real_s) * self.effective_speedup
        n = int((target_s - self._steps * self.dt_s) / self.dt_s)
        pos_per_step = self.telemetry.position_real_hz() / self.effective_speedup * self.dt_s
        max_steps = _MAX_STEPS_PER_LOOP
        if pos_per_step > 0:
            max_steps = max(1, min(max_steps, int(_MAX_POSITION_BURST / pos_per_step)))
        if n > max_steps:
            # Falling behind: let the simulated clock slip rather than spiral or burst.
            self._clock_sim_s -= (n - max_steps) * self.dt_s
            n = max_steps
        for _ in range(n):
            self._steps += 1
            self.nav.step(self.dt_s)
            self.nav.sim_time_s = self._steps * self.dt_s  # no float drift
            if self.nav.events:
                self.drain_events()
            # Position samples at their simulated instants, built from this very step's state.
            self._send_telemetry(self.telemetry.due_sim(self.nav.sim_time_s))

    def drain_events(self) -> None:
        """Send what the navigator queued: reached, current, state changes, status texts."""
        drain_events(self)
