"""The navigator's vocabulary: result codes, tunables, events, the current leg, and the
surface of the navigator that mission execution drives (:class:`MissionCursor`).

Kept apart from :mod:`~mavsurv.emulator.navigator` so that
:mod:`~mavsurv.emulator.execution` can be typed against the navigator without
importing it (no import circle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from mavsurv.emulator.dynamics import Body, Limits
from mavsurv.emulator.geofence import Geofence
from mavsurv.emulator.payload import Captured, Payload
from mavsurv.emulator.protocol import Note
from mavsurv.mission.items import MissionItem

#: MAV_RESULT values (common.xml).
ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4
#: MAV_LANDED_STATE values.
ON_GROUND, IN_AIR, TAKING_OFF, LANDING = 1, 2, 3, 4
#: MISSION_STATE values (MISSION_CURRENT.mission_state).
NO_MISSION, NOT_STARTED, ACTIVE, PAUSED, COMPLETE = 1, 2, 3, 4, 5

#: Length of the reached-items history kept for snapshots.
MAX_REACHED_KEPT = 10_000


@dataclass(slots=True)
class FlightParams:
    """Tunables behind the PARAM interface (SI units; the param layer converts)."""

    cruise_speed_m_s: float = 10.0
    acceptance_radius_m: float = 2.0
    takeoff_alt_m: float = 10.0
    rtl_alt_m: float = 30.0
    land_speed_m_s: float = 1.5


@dataclass(frozen=True, slots=True)
class Reached:
    """MISSION_ITEM_REACHED for ``seq``."""

    seq: int


@dataclass(frozen=True, slots=True)
class CurrentChanged:
    """The current mission item (or mission state) changed: send MISSION_CURRENT."""

    seq: int


@dataclass(frozen=True, slots=True)
class StateChanged:
    """Armed, mode or landed state changed: send HEARTBEAT / EXTENDED_SYS_STATE now."""

    what: str
    value: str


Event = Reached | CurrentChanged | StateChanged | Note | Captured


@dataclass(slots=True)
class Leg:
    """Progress through the current item (or the current RTL/land/takeoff manoeuvre)."""

    phase: str = "start"
    hold_until_s: float = math.inf
    target: tuple[float, float, float] | None = None
    #: Fly-through waypoints: where the next leg goes (None = stop at the target), and the
    #: speed wanted ``pass_at_m`` before the target, on the acceptance circle (0 = stop; see
    #: :func:`~mavsurv.emulator.execution.corner_speed_m_s`).
    next_pos: tuple[float, float, float] | None = None
    pass_m_s: float = 0.0
    pass_at_m: float = 0.0


class MissionCursor(Protocol):
    """What mission execution reads and drives on the navigator."""

    flavour: str
    body: Body
    limits: Limits
    params: FlightParams
    items: tuple[MissionItem, ...]
    current_seq: int
    finished: bool
    jumps: dict[int, int]
    leg: Leg
    sim_time_s: float
    speed_m_s: float | None
    payload: Payload
    geofence: Geofence
    events: list[Event]

    @property
    def landed(self) -> bool: ...

    def advance(self, to: int | None = None) -> None: ...
    def alt_of(self, it: MissionItem) -> float: ...
    def pos_of(self, it: MissionItem) -> tuple[float, float, float]: ...
    def change_speed(self, speed_m_s: float) -> int: ...
    def finish(self) -> None: ...
    def hold_target(self) -> tuple[float, float, float] | None: ...
    def rtl_target(self) -> tuple[float, float, float] | None: ...
    def mark_reached(self, seq: int) -> None: ...
    def note(self, text: str, severity: int = 6, event: str = "note") -> None: ...
    def touchdown(self) -> None: ...
