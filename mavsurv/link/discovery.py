"""Finding the vehicle on a link: the first autopilot HEARTBEAT, a chosen sysid/compid, or a refusal
when several vehicles answer and none was chosen.

Only autopilots count (other ground stations, cameras and gimbals send
HEARTBEATs with ``MAV_TYPE_GCS`` or ``MAV_AUTOPILOT_INVALID``).  Without a
target, a ``discover_s`` window after the first vehicle HEARTBEAT catches a
second vehicle (vehicles send one a second, MAVLink heartbeat microservice).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from mavsurv.errors import InputError, LinkTimeout
from mavsurv.link.pump import MessagePump
from mavsurv.link.records import AUTOPILOT_NAMES
from mavsurv.wire.dialect import mavlink

#: Say that we wait after this long without a vehicle HEARTBEAT.
ANNOUNCE_AFTER_S = 0.5


def vehicle_list(heard: dict[tuple[int, int], Any]) -> str:
    """``sysid 1 compid 1 (px4), sysid 2 compid 1 (ardupilot)``."""
    return ", ".join(f"sysid {s} compid {c} ({AUTOPILOT_NAMES.get(m.autopilot, 'generic')})"
                     for (s, c), m in sorted(heard.items()))


def wait_for_vehicle(
    pump: MessagePump, timeout_s: float, *, sysid: int | None = None, compid: int | None = None,
    discover_s: float = 0.0, status: Callable[[str], None] | None = None,
) -> Any:
    """The HEARTBEAT of the vehicle to talk to.

    Raises:
        LinkTimeout: no (matching) vehicle within ``timeout_s``; names the vehicles heard.
        InputError: several vehicles heard in the discovery window and no ``sysid`` given.
    """
    deadline = time.monotonic() + timeout_s
    announce_at = time.monotonic() + ANNOUNCE_AFTER_S if status is not None else math.inf
    heard: dict[tuple[int, int], Any] = {}
    chosen: Any = None
    while True:
        msg = pump._recv(min(deadline, announce_at), frozenset({"HEARTBEAT"}))
        if msg is None and chosen is None and time.monotonic() < deadline and announce_at < math.inf:
            announce_at = math.inf
            if status is not None:
                status(f"waiting for a heartbeat from {pump.address}…")
            continue
        if msg is None:
            if chosen is not None:
                break  # the discovery window ran to its end
            which = "" if sysid is None else f" from sysid {sysid}"
            which += "" if compid is None else f" compid {compid}"
            others = f"; heard only {vehicle_list(heard)}" if heard else ""
            raise LinkTimeout("heartbeat", pump.address,
                              detail=f"no vehicle HEARTBEAT{which} in {timeout_s:g} s{others}")
        if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
            continue
        key = (msg.get_srcSystem(), msg.get_srcComponent())
        heard[key] = msg
        if (sysid is not None and key[0] != sysid) or (compid is not None and key[1] != compid):
            continue
        if sysid is not None or discover_s <= 0:
            return msg
        if chosen is None:
            chosen = msg
            deadline = min(deadline, time.monotonic() + discover_s)
    if len(heard) > 1:
        raise InputError(f"{len(heard)} vehicles heard at {pump.address}: {vehicle_list(heard)}; "
                         "choose one with --target-sysid (and --target-compid)")
    return chosen
