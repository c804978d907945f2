"""The emulator's public view of itself: :class:`VehicleState` snapshots, and the
checks on its constructor arguments.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from mavsurv.emulator.battery import Battery
from mavsurv.emulator.dynamics import Geo
from mavsurv.emulator.navigator import Navigator
from mavsurv.mission.items import AUTOPILOTS


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleState:
    """A consistent snapshot of the emulated vehicle."""

    armed: bool
    mode: str
    lat_deg: float
    lon_deg: float
    rel_alt_m: float
    current_seq: int
    reached_seqs: tuple[int, ...]
    sim_time_s: float
    landed: bool
    mission_state: int
    ground_speed_m_s: float
    mission_finished: bool
    speedup: float = 1.0
    """The effective speed-up (simulated s per real s) the clock runs at now: the
    requested one, or lower when position telemetry would exceed its real-time ceiling."""
    errors: int = 0
    """Messages that parsed but could not be handled (absurd content), and loop errors."""
    parse_errors: int = 0
    """Frames that did not parse: garbage, bad CRC, unknown id, bad or missing signature."""
    signature_rejects: int = 0
    """Of the parse errors, frames refused by MAVLink 2 signing (unsigned, wrong key, replayed)."""
    photos: int = 0
    """Photos the camera took since boot (IMAGE_START_CAPTURE / DO_DIGICAM_CONTROL items)."""
    roi_latlon: tuple[float, float] | None = None
    """The camera's region of interest (DO_SET_ROI_LOCATION), or None."""
    recording: bool = False
    """Video running (VIDEO_START_CAPTURE .. VIDEO_STOP_CAPTURE)."""
    gimbal_pitch_deg: float = 0.0
    """Gimbal pitch now (negative = down): at the ROI if one is set, else as commanded."""
    heading_deg: float | None = None
    """The reported heading (GLOBAL_POSITION_INT.hdg), degrees from north; None = unknown."""
    battery_pct: int | None = None
    """Battery charge left in percent (BATTERY_STATUS.battery_remaining); None: no battery modelled."""
    battery_v: float | None = None
    """Battery voltage under the present load; None: no battery modelled."""
    battery_swaps: int = 0
    """Batteries swapped since boot (landed and disarmed for ``swap_s``)."""
    failed: bool = False
    """A simulated failure brought it down (``fail``); it stays down."""


def vehicle_state(nav: Navigator, geo: Geo, speedup: float, *, battery: Battery | None = None, failed: bool = False,
                  **counters: int) -> VehicleState:
    """A frozen view of the navigator (the caller holds the emulator's lock)."""
    lat, lon = geo.to_latlon(nav.body.e_m, nav.body.n_m)
    pl, b = nav.payload, nav.body
    here = (b.e_m, b.n_m, b.u_m)
    yaw = pl.heading_rad(here)
    if yaw is None and b.ground_speed_m_s >= 0.1:
        yaw = math.atan2(b.ve_m_s, b.vn_m_s)
    return VehicleState(
        armed=nav.armed,
        mode=nav.mode,
        lat_deg=lat,
        lon_deg=lon,
        rel_alt_m=nav.body.u_m,
        current_seq=nav.current_seq,
        reached_seqs=tuple(nav.reached),
        sim_time_s=nav.sim_time_s,
        landed=nav.landed,
        mission_state=nav.mission_state,
        ground_speed_m_s=nav.body.ground_speed_m_s,
        mission_finished=nav.finished,
        speedup=speedup,
        **counters,
        photos=pl.photos,
        roi_latlon=None if pl.roi is None else geo.to_latlon(pl.roi[0], pl.roi[1]),
        recording=pl.recording,
        gimbal_pitch_deg=pl.pitch_deg(here),
        heading_deg=None if yaw is None else math.degrees(yaw) % 360.0,
        battery_pct=None if battery is None else battery.remaining_pct,
        battery_v=None if battery is None else battery.voltage_v,
        battery_swaps=0 if battery is None else battery.swaps,
        failed=failed,
    )


def wait_for(snapshot: Callable[[], VehicleState], predicate: Callable[[VehicleState], bool],
             timeout_s: float) -> VehicleState:
    """Poll ``snapshot`` until ``predicate`` holds; raise TimeoutError after ``timeout_s`` real seconds."""
    deadline = time.monotonic() + timeout_s
    while not predicate(s := snapshot()):
        if time.monotonic() > deadline:
            raise TimeoutError(f"condition not met within {timeout_s} s; last state {s}")
        time.sleep(0.01)
    return s


def check_arguments(
    *, autopilot: str, speedup: float, dt_s: float, fault_direction: str, home: tuple[float, ...], port: int
) -> None:
    """Raise ValueError naming the first constructor argument that is not understood."""
    if autopilot not in AUTOPILOTS:
        raise ValueError(f"autopilot={autopilot!r} not understood (px4 or ardupilot).")
    if not (math.isfinite(speedup) and 0.1 <= speedup <= 10000):
        raise ValueError(f"speedup={speedup} not understood (0.1 .. 10000).")
    if not (math.isfinite(dt_s) and 0.001 <= dt_s <= 1.0):
        raise ValueError(f"dt_s={dt_s} not understood.")
    if fault_direction not in ("both", "in", "out"):
        raise ValueError(f"fault_direction={fault_direction!r} not understood.")
    if len(home) != 3:
        raise ValueError(f"home={home!r} not understood (lat_deg, lon_deg, alt_m).")
    if not 0 <= port <= 65535:
        raise ValueError(f"port={port} not understood.")
