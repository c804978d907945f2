"""Several emulated vehicles in one loop with one simulated clock: on one UDP port, or a port each.

* **One port** (default), like a mesh telemetry radio: every vehicle hears every datagram
  that arrives on the shared socket and answers only what is for it (``target_system`` its
  sysid, or 0 = broadcast: :meth:`~mavsurv.emulator.handlers.Dispatcher.datagram`, as
  ArduPilot's ``MAVLink_routing::check_and_forward`` and PX4's ``MavlinkReceiver`` handlers
  do); all their messages go out of that one socket, so a ground station sees the whole
  fleet on one link.
* **A port each** (``port_per_vehicle``), like PX4 SITL instances: vehicle ``i`` (sysid
  ``i + 1``) listens on ``port + i``, as PX4's ``ROMFS/px4fmu_common/init.d-posix/px4-rc.mavlink``
  gives instance ``i`` ``udp_offboard_port_local=14580+i`` and ``rcS`` ``MAV_SYS_ID=i+1``
  (``port`` 0: an ephemeral port each).

Each vehicle keeps its own mission, parameters, state, battery, faults and MAVLink sequence
numbers (it is an :class:`~mavsurv.emulator.vehicle.Emulator`, served without its own thread).
One thread steps them all to the same number of physics steps of the shared
:class:`~mavsurv.emulator.clock.SimClock`, so their simulated times never differ.  The
position-telemetry ceiling holds for the fleet's total (the ground station digests all of
it): the speed-up is limited to the smallest vehicle ceiling divided by the number of vehicles.
"""

from __future__ import annotations

import logging
import math
import select
import socket
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from mavsurv.emulator.battery import ACTIONS, BatterySpec
from mavsurv.emulator.clock import SimClock, max_steps
from mavsurv.emulator.commands import MSG_GLOBAL_POSITION_INT
from mavsurv.emulator.fault_modes import FaultModes
from mavsurv.emulator.sockets import bind_udp, receive
from mavsurv.emulator.state import VehicleState, wait_for
from mavsurv.emulator.vehicle import DEFAULT_HOME, Emulator
from mavsurv.mission.items import MissionItem

logger = logging.getLogger(__name__)

_FLEET_OWNS = ("sysid", "port", "host", "speedup", "home", "faults", "battery", "remote")
MAX_VEHICLES = 250


class EmulatedFleet:
    """``n_vehicles`` emulated vehicles, system ids 1..N, sharing one simulated clock.

    Use as a context manager::

        with EmulatedFleet(3, speedup=50, endurance_s=1200) as fleet:
            conn = mavutil.mavlink_connection(f"udpout:{fleet.addresses[0]}")

    Args:
        n_vehicles: how many (1 .. 250); their system ids are 1..N.
        port_per_vehicle: a port each (``port + i``) instead of one shared port.
        speedup: simulated seconds per real second (the whole fleet).
        home: (lat_deg, lon_deg, alt_m AMSL) of every vehicle's home, or one per vehicle.
        host: address to bind.
        port: the shared port, or the first of the per-vehicle ports (0 = ephemeral).
        remote: also send to this (host, port) from the start (per vehicle: port + i).
        endurance_s: each vehicle's battery lasts this long in flight (None: no battery modelled).
        swap_s: landed and disarmed this long, a vehicle's battery is full again (0 = never).
        battery_action: battery failsafe, "rtl", "land" or "warn" (:mod:`~mavsurv.emulator.battery`).
        faults: failing-vehicle modes per system id (the others behave), e.g. ``{2: FaultModes(nack_at=0)}``.
        position_hz: GLOBAL_POSITION_INT rate of every vehicle in simulated Hz (None: the default 5 Hz),
            as PX4's ``MAV_x_RATE``/ArduPilot's ``SRx_POSITION`` set it; a lower rate raises the speed-up ceiling.
        **vehicle_options: passed to every :class:`~mavsurv.emulator.vehicle.Emulator` (autopilot, dt_s, ...).

    Raises:
        ValueError: an argument is not understood (naming it).
    """

    def __init__(
        self,
        n_vehicles: int,
        *,
        port_per_vehicle: bool = False,
        speedup: float = 1.0,
        home: tuple[float, float, float] | Sequence[tuple[float, float, float]] = DEFAULT_HOME,
        host: str = "127.0.0.1",
        port: int = 0,
        remote: tuple[str, int] | None = None,
        endurance_s: float | None = None,
        swap_s: float = 0.0,
        battery_action: str = "rtl",
        faults: Mapping[int, FaultModes] | None = None,
        position_hz: float | None = None,
        **vehicle_options: Any,
    ) -> None:
        if not 1 <= n_vehicles <= MAX_VEHICLES:
            raise ValueError(f"n_vehicles={n_vehicles} not understood (1 .. {MAX_VEHICLES}).")
        if bad := [k for k in vehicle_options if k in _FLEET_OWNS]:
            raise ValueError(f"{bad[0]}= is set by the fleet, not per vehicle.")
        homes = _homes(home, n_vehicles)
        if position_hz is not None and not (math.isfinite(position_hz) and 0 < position_hz <= 50):
            raise ValueError(f"position_hz={position_hz} not understood (0 < Hz <= 50).")
        if battery_action not in ACTIONS:
            raise ValueError(f"battery_action={battery_action!r} not understood ({', '.join(ACTIONS)}).")
        faults = dict(faults or {})
        if bad_ids := sorted(set(faults) - set(range(1, n_vehicles + 1))):
            raise ValueError(f"faults for sysid {bad_ids[0]}: no such vehicle (1 .. {n_vehicles}).")
        if any(f.reboot_at is not None for f in faults.values()):
            raise ValueError("reboot_at is not supported in a fleet (a reboot restarts the vehicle's clock).")
        if port_per_vehicle and port and port + n_vehicles - 1 > 65535:
            raise ValueError(f"port={port} not understood: ports {port}..{port + n_vehicles - 1} exceed 65535.")
        battery = None if endurance_s is None else BatterySpec(endurance_s=endurance_s, swap_s=swap_s,
                                                                  action=battery_action)
        self.port_per_vehicle, self.host, self._req_port = port_per_vehicle, host, port
        self.vehicles: tuple[Emulator, ...] = tuple(
            Emulator(speedup=speedup, home=homes[i], host=host, sysid=i + 1, battery=battery,
                     faults=faults.get(i + 1),
                     remote=None if remote is None else (remote[0], remote[1] + (i if port_per_vehicle else 0)),
                     **vehicle_options)
            for i in range(n_vehicles))
        self.speedup = float(speedup)
        if position_hz is not None:
            for v in self.vehicles:
                v.telemetry.streams[MSG_GLOBAL_POSITION_INT].rate_hz = float(position_hz)
        first = self.vehicles[0]
        self.clock = SimClock(first.dt_s, self._ceiling())
        for v in self.vehicles:
            v.clock = self.clock  # one simulated time for the whole fleet
            v.telemetry.speedup = self.clock.speedup
            v.log_sysid = True
        self._socks: list[socket.socket] = []
        self._routes: list[tuple[socket.socket, tuple[Emulator, ...]]] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()  # held while the loop steps the fleet: snapshots() sees one instant
        self._thread: threading.Thread | None = None
        self._wake: tuple[socket.socket, socket.socket] | None = None
        self.errors = 0

    # ------------------------------------------------------------ lifecycle
    def __enter__(self) -> EmulatedFleet:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        """Bind the socket(s), attach the vehicles and start the loop thread.

        Raises:
            OSError: an address cannot be bound or a log opened (nothing is left open then).
        """
        if self._thread is not None:
            return
        now = time.monotonic()
        try:
            if self.port_per_vehicle:
                for i, v in enumerate(self.vehicles):
                    self._socks.append(bind_udp(self.host, self._req_port + i if self._req_port else 0))
                    self._routes.append((self._socks[-1], (v,)))
            else:
                self._socks.append(bind_udp(self.host, self._req_port))
                self._routes.append((self._socks[0], self.vehicles))
            for sock, vs in self._routes:
                for v in vs:
                    v.attach(sock, now, start_clock=False)
        except OSError:
            self._close()
            raise
        self.clock.start(now)
        self._stop.clear()
        self._wake = socket.socketpair()
        self._thread = threading.Thread(target=self._run, name=f"fleet-{self.addresses[0]}", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the loop and close the sockets and logs."""
        self._stop.set()
        if self._thread is not None and self._wake is not None:
            self._wake[1].send(b"\0")
            self._thread.join(timeout=5.0)
            self._thread = None
            for w in self._wake:
                w.close()
            self._wake = None
        self._close()

    def _close(self) -> None:
        for v in self.vehicles:
            v.detach()
        for s in self._socks:
            s.close()
        self._socks.clear()
        self._routes.clear()

    # --------------------------------------------------------------- queries
    @property
    def sysids(self) -> tuple[int, ...]:
        """The vehicles' system ids, 1..N."""
        return tuple(v.sysid for v in self.vehicles)

    @property
    def addresses(self) -> tuple[str, ...]:
        """``HOST:PORT`` to connect to (``--udp``, pymavlink ``udpout:``): one shared, or one per vehicle."""
        if not self._socks:
            raise RuntimeError("fleet not started")
        return tuple(dict.fromkeys(v.address for v in self.vehicles))

    def address_of(self, sysid: int) -> str:
        """Where vehicle ``sysid`` listens (the shared address on one port)."""
        return self.vehicle(sysid).address

    def vehicle(self, sysid: int) -> Emulator:
        """The emulator of system id ``sysid``.

        Raises:
            KeyError: no such vehicle.
        """
        if not 1 <= sysid <= len(self.vehicles):
            raise KeyError(f"sysid {sysid}: no such vehicle (1 .. {len(self.vehicles)})")
        return self.vehicles[sysid - 1]

    def sim_time_s(self) -> float:
        """The fleet's simulated time (every vehicle's)."""
        return self.clock.sim_time_s

    @property
    def effective_speedup(self) -> float:
        """The speed-up the shared clock runs at now."""
        return self.clock.speedup

    def snapshot(self, sysid: int) -> VehicleState:
        """A frozen view of vehicle ``sysid`` (battery included)."""
        return self.vehicle(sysid).snapshot()

    def snapshots(self) -> dict[int, VehicleState]:
        """Every vehicle at one simulated instant (between two turns of the loop), by system id."""
        with self._lock:
            return {v.sysid: v.snapshot() for v in self.vehicles}

    def mission(self, sysid: int, mission_type: int = 0) -> tuple[MissionItem, ...]:
        """The items vehicle ``sysid`` stores (as on the wire)."""
        return self.vehicle(sysid).mission(mission_type)

    def fail(self, sysid: int, at_sim_s: float) -> None:
        """Vehicle ``sysid`` lands at simulated time ``at_sim_s`` and stays down (a lost drone)."""
        self.vehicle(sysid).fail(at_sim_s)

    def wait_until(self, sysid: int, predicate: Callable[[VehicleState], bool], timeout_s: float) -> VehicleState:
        """Poll vehicle ``sysid`` until ``predicate`` holds; TimeoutError after ``timeout_s`` real seconds."""
        return wait_for(self.vehicle(sysid).snapshot, predicate, timeout_s)

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        assert self._wake is not None
        waitables = [*self._socks, self._wake[0]]
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                with self._lock:
                    self._iteration(now)
            except Exception:  # the loop must survive anything; record it and go on
                self.errors += 1
                logger.exception("fleet loop error")
            wait = min(v.next_wake_s(now) for v in self.vehicles) - time.monotonic()
            if wait > 0:
                try:
                    select.select(waitables, [], [], wait)
                except (OSError, ValueError):
                    return  # closed under us by stop()

    def _ceiling(self) -> float:
        """The speed-up now: the requested one, or the fleet's position-telemetry ceiling if lower."""
        return min(self.speedup, min(v.telemetry.max_speedup() for v in self.vehicles) / len(self.vehicles))

    def _iteration(self, now: float) -> None:
        for sock, vs in self._routes:
            for data, addr in receive(sock):
                for v in vs:  # a mesh radio: every vehicle hears it, each keeps what is for it
                    v.faults_in.push(data, addr, now)
        eff = self._ceiling()
        for v in self.vehicles:
            v.set_speedup(now, eff)
        n = self.clock.due_steps(now, max_steps(sum(v.position_per_step() for v in self.vehicles)))
        for v in self.vehicles:
            try:
                v.process(now, steps=n)
            except Exception:
                v.errors += 1
                logger.exception("fleet vehicle %d loop error", v.sysid)
        self.clock.steps += n
        flush_at = time.monotonic()
        for v in self.vehicles:
            v.flush(flush_at)


def _homes(home: Any, n: int) -> list[tuple[float, float, float]]:
    """One home per vehicle from one home or a list of them."""
    if len(home) == 3 and all(isinstance(x, int | float) for x in home):
        return [tuple(home)] * n
    homes = [tuple(h) for h in home]
    if len(homes) != n:
        raise ValueError(f"home: {len(homes)} homes for {n} vehicles.")
    return homes


__all__ = ["MAX_VEHICLES", "EmulatedFleet"]
