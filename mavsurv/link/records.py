"""Records and names of the ground-station link: protocol timeouts (:class:`LinkParams`),
what an upload did (:class:`UploadResult`), result-code names and item conversion.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from mavsurv.errors import LinkError
from mavsurv.mission.items import (
    GLOBAL_FRAMES,
    MavCmd,
    MavMissionResult,
    Mission,
    MissionItem,
    deg_to_e7,
)
from mavsurv.wire.dialect import mavlink

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER
AUTOPILOT_NAMES = {12: "px4", 3: "ardupilot"}  # HEARTBEAT.autopilot (MAV_AUTOPILOT)

ProgressFn = Callable[[int, int], None]
StatusFn = Callable[[str], None]


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkParams:
    """Timeouts and retries of the mission protocol (devguide defaults).

    Args:
        timeout_s: wait for a transaction step (MISSION_COUNT -> first request, final ACK, COMMAND_ACK).
        item_timeout_s: wait for the next item request (upload) or item (download).
        retries: re-sends of one message before giving up.
        ready_timeout_s: how long MAV_MISSION_NO_SPACE at the start of an upload is retried.
        heartbeat_period_s: our own GCS HEARTBEAT period.
    """

    timeout_s: float = 1.5
    item_timeout_s: float = 0.25
    retries: int = 5
    ready_timeout_s: float = 10.0
    heartbeat_period_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("timeout_s", "item_timeout_s", "heartbeat_period_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v} not understood.")
        if not (math.isfinite(self.ready_timeout_s) and self.ready_timeout_s >= 0):
            raise ValueError(f"ready_timeout_s={self.ready_timeout_s} not understood.")
        if self.retries < 0:
            raise ValueError(f"retries={self.retries} not understood.")


@dataclass(frozen=True, slots=True, kw_only=True)
class UploadResult:
    """What an upload did.

    Args:
        counts: items uploaded per type label ("mission", "fence", "rally").
        verified: the read-back matched.
        acknowledged: the vehicle's final MISSION_ACK(ACCEPTED) was received for every type.
        elapsed_s: wall time of the transfer (and verification).
    """

    counts: dict[str, int]
    verified: bool
    acknowledged: bool
    elapsed_s: float

    def summary(self) -> str:
        """One line, e.g. ``24 mission + 5 fence items, verified, 0.31 s``."""
        parts = " + ".join(f"{n} {label}" for label, n in self.counts.items())
        if self.verified:
            # A matching read-back shows the vehicle holds the mission even when its final ACK was lost.
            state = "verified" if self.acknowledged else "verified (final MISSION_ACK lost; the read-back matches)"
        else:
            state = "acknowledged, not verified"
        one = len(self.counts) == 1 and sum(self.counts.values()) == 1
        return f"{parts} item{'' if one else 's'}, {state}, {self.elapsed_s:.2f} s"


def result_name(code: int) -> str:
    """MAV_MISSION_RESULT code -> name (``MAV_MISSION_NO_SPACE``)."""
    try:
        return MavMissionResult(code).name
    except ValueError:
        return f"MAV_MISSION_RESULT {code}"


def mav_result_name(code: int) -> str:
    """MAV_RESULT code -> name (``MAV_RESULT_DENIED``)."""
    entry = mavlink.enums["MAV_RESULT"].get(code)
    return entry.name if entry is not None else f"MAV_RESULT {code}"


def item_from_msg(msg: Any) -> MissionItem:
    """A MISSION_ITEM_INT (or legacy float MISSION_ITEM) message -> MissionItem."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        if msg.frame in GLOBAL_FRAMES:
            x, y = deg_to_e7(x), deg_to_e7(y)
        else:
            x, y = round(x), round(y)
    try:
        return MissionItem.from_wire(
            msg, current=min(int(msg.current), 1), autocontinue=min(int(msg.autocontinue), 1),
            x=int(x), y=int(y),
        )
    except ValueError as exc:
        raise LinkError(f"vehicle sent an unusable item {msg.seq}: {exc}") from None


def uses_home_slot(vehicle_autopilot: str, mission: Mission) -> bool:
    """Whether seq 0 is the vehicle's home slot: an ArduPilot vehicle, or an unknown one given an ArduPilot mission."""
    return vehicle_autopilot == "ardupilot" or (vehicle_autopilot == "generic" and mission.autopilot == "ardupilot")


def command_label(command: int) -> str:
    """MAV_CMD code -> name (``MISSION_START``), for messages."""
    try:
        return MavCmd(command).name
    except ValueError:
        return f"command {command}"


def with_items(mission: Mission, items: Sequence[MissionItem]) -> Mission:
    """A copy of ``mission`` with other mission items."""
    return replace(mission, items=tuple(items))
