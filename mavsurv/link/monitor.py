"""Listen to every vehicle on one link, read-only: telemetry as plain records for a live view.

Unlike :class:`~mavsurv.link.vehicle_link.VehicleLink`, which talks to one vehicle,
a :class:`Monitor` hears every system on the link (a mesh radio carries several)
and sends nothing but our ground-station HEARTBEAT (so that a vehicle that streams
to the GCS it hears keeps streaming): no command, no stream-rate request.  An
ArduPilot vehicle streams its telemetry at its ``SRn_*`` rates; PX4 streams to any
GCS it hears by default.

Messages are turned into :class:`Telemetry` records here, so that nothing above
the link layer sees a pymavlink object.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mavsurv.link.address import Address, resolve
from mavsurv.link.pump import open_connection, send_gcs_heartbeat
from mavsurv.link.records import GCS_COMPONENT_ID, GCS_SYSTEM_ID
from mavsurv.link.vehicle_commands import GPS_FIX
from mavsurv.wire.dialect import mavlink, mavutil

#: MAV_TYPEs that are not vehicles (ground stations, gimbals, cameras, ...): ignored.
_NOT_VEHICLES = frozenset({6, 18, 26, 27, 30, 31})


@dataclass(frozen=True, slots=True, kw_only=True)
class Telemetry:
    """What one message said about one vehicle: only the fields it carries are set."""

    sysid: int
    time_s: float
    heartbeat: bool = False
    mode: str | None = None
    armed: bool | None = None
    autopilot: str | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None
    rel_alt_m: float | None = None
    heading_deg: float | None = None
    current_seq: int | None = None
    battery_pct: int | None = None
    gps_fix: str | None = None
    satellites: int | None = None

    def __post_init__(self) -> None:
        if not 1 <= self.sysid <= 255:
            raise ValueError(f"sysid={self.sysid} not understood.")
        if not math.isfinite(self.time_s):
            raise ValueError(f"time_s={self.time_s} not understood.")


def telemetry(msg: Any, now_s: float) -> Telemetry | None:
    """The record for one vehicle message, or None for a message the live view does not use."""
    kind = msg.get_type()
    sysid = int(msg.get_srcSystem())
    if not 1 <= sysid <= 255 or sysid == GCS_SYSTEM_ID:
        return None
    if kind == "HEARTBEAT":
        if msg.type in _NOT_VEHICLES:
            return None
        ap = "ardupilot" if msg.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA else \
            "px4" if msg.autopilot == mavlink.MAV_AUTOPILOT_PX4 else f"autopilot {msg.autopilot}"
        return Telemetry(sysid=sysid, time_s=now_s, heartbeat=True, mode=mavutil.mode_string_v10(msg),
                         armed=bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED), autopilot=ap)
    if kind == "GLOBAL_POSITION_INT":
        hdg = None if msg.hdg == 65535 else msg.hdg / 100.0
        return Telemetry(sysid=sysid, time_s=now_s, lat_deg=msg.lat / 1e7, lon_deg=msg.lon / 1e7,
                         rel_alt_m=msg.relative_alt / 1000.0, heading_deg=hdg)
    if kind == "MISSION_CURRENT":
        return Telemetry(sysid=sysid, time_s=now_s, current_seq=int(msg.seq))
    if kind in ("SYS_STATUS", "BATTERY_STATUS"):
        pct = int(msg.battery_remaining)
        return None if pct < 0 else Telemetry(sysid=sysid, time_s=now_s, battery_pct=pct)
    if kind == "GPS_RAW_INT":
        sats = None if msg.satellites_visible == 255 else int(msg.satellites_visible)
        return Telemetry(sysid=sysid, time_s=now_s, gps_fix=GPS_FIX.get(msg.fix_type, f"fix type {msg.fix_type}"),
                         satellites=sats)
    return None


class Monitor:
    """Read every vehicle's telemetry from one link in a background thread.

    Args:
        address: where the vehicles are.
        on_telemetry: called (in the monitor's thread) with each :class:`Telemetry`.
        heartbeat_period_s: our GCS heartbeat's period.
    """

    def __init__(self, address: Address, on_telemetry: Callable[[Telemetry], None],
                 heartbeat_period_s: float = 1.0) -> None:
        if not heartbeat_period_s > 0:
            raise ValueError(f"heartbeat_period_s={heartbeat_period_s} not understood.")
        self.address = address
        self._on = on_telemetry
        self._period_s = heartbeat_period_s
        self._conn = open_connection(resolve(address), GCS_SYSTEM_ID, GCS_COMPONENT_ID)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="mavsurv-monitor", daemon=True)
        self.messages = 0

    def start(self) -> Monitor:
        """Start listening."""
        self._thread.start()
        return self

    def _heartbeat(self) -> None:
        with contextlib.suppress(OSError):  # a link that is not up yet: the next period tries again
            send_gcs_heartbeat(self._conn)

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._heartbeat()
                next_hb = now + self._period_s
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError):  # a closed socket at shutdown, or a peer gone
                if self._stop.is_set():
                    return
                time.sleep(0.1)
                continue
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            self.messages += 1
            rec = telemetry(msg, time.monotonic())
            if rec is not None:
                self._on(rec)

    def close(self) -> None:
        """Stop the thread and close the link."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        with contextlib.suppress(OSError):
            self._conn.close()

    def __enter__(self) -> Monitor:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
