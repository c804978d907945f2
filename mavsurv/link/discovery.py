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
#: How often the wait looks whether our datagrams are being refused.
REFUSAL_POLL_S = 0.25
#: A CLI wait with the default --timeout-s ends this long after the first "port unreachable"
#: when nothing was received meanwhile: nothing listens at that port.  Long enough for a
#: vehicle started at the same moment (``mavsurv emulate ... &``) to bind its port first.
REFUSED_GIVE_UP_S = 5.0


def vehicle_list(heard: dict[tuple[int, int], Any]) -> str:
    """``sysid 1 compid 1 (px4), sysid 2 compid 1 (ardupilot)``."""
    return ", ".join(f"sysid {s} compid {c} ({AUTOPILOT_NAMES.get(m.autopilot, 'generic')})"
                     for (s, c), m in sorted(heard.items()))


def wait_for_vehicle(
    pump: MessagePump, timeout_s: float, *, sysid: int | None = None, compid: int | None = None,
    discover_s: float = 0.0, status: Callable[[str], None] | None = None, hint: str = "",
    refused_give_up_s: float | None = None,
) -> Any:
    """The HEARTBEAT of the vehicle to talk to.

    Args:
        pump: the link.
        timeout_s: the longest wait for the vehicle's HEARTBEAT.
        sysid: talk to this system only.
        compid: and to this component of it.
        discover_s: after the first vehicle HEARTBEAT, listen this long for others.
        status: told ``waiting for a heartbeat from ADDRESS (up to N s)…`` when none came in
            the first :data:`ANNOUNCE_AFTER_S`.
        hint: appended to the timeout message (what to check: see ``Address.silence_hint``).
        refused_give_up_s: give up this long after the first of our datagrams came back
            "port unreachable" when nothing at all was received meanwhile (nothing listens
            there: a wrong port); None waits the whole ``timeout_s``.  Only links that see
            such refusals (:meth:`MessagePump.watch_refusals`) can end early.

    Raises:
        LinkTimeout: no (matching) vehicle within ``timeout_s`` (or refused for ``refused_give_up_s``);
            names the address, the vehicles heard and ``hint``.
        InputError: several vehicles heard in the discovery window and no ``sysid`` given.
    """
    began = time.monotonic()
    deadline = began + timeout_s
    announce_at = began + ANNOUNCE_AFTER_S if status is not None else math.inf
    heard: dict[tuple[int, int], Any] = {}
    chosen: Any = None
    tail = f"; {hint}" if hint else ""
    while True:
        wake = min(deadline, announce_at)
        if refused_give_up_s is not None and chosen is None:
            wake = min(wake, time.monotonic() + REFUSAL_POLL_S)
        msg = pump._recv(wake, frozenset({"HEARTBEAT"}))
        now = time.monotonic()
        if msg is None and chosen is None and now < deadline:
            if now >= announce_at:
                announce_at = math.inf
                if status is not None:
                    status(f"waiting for a heartbeat from {pump.address} (up to {timeout_s:g} s)…")
            refused = pump.refused_for_s(now)
            if refused_give_up_s is not None and refused is not None and refused >= refused_give_up_s:
                raise LinkTimeout("heartbeat", pump.address,
                                  detail=f"nothing listens there (our datagrams came back 'port unreachable' "
                                         f"for {refused:.0f} s){tail}")
            continue
        if msg is None:
            if chosen is not None:
                break  # the discovery window ran to its end
            which = "" if sysid is None else f" from sysid {sysid}"
            which += "" if compid is None else f" compid {compid}"
            others = f"; heard only {vehicle_list(heard)}" if heard else ""
            raise LinkTimeout("heartbeat", pump.address,
                              detail=f"no vehicle HEARTBEAT{which} in {timeout_s:g} s{others}{tail}")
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
            announce_at = math.inf  # a vehicle answered: no "waiting" line, and the window runs to its end
            deadline = min(deadline, time.monotonic() + discover_s)
    _refuse_several(pump, heard)
    return chosen


def _refuse_several(pump: MessagePump, heard: dict[tuple[int, int], Any]) -> None:
    if len(heard) > 1:
        raise InputError(f"{len(heard)} vehicles heard at {pump.address}: {vehicle_list(heard)}; "
                         "choose one with --target-sysid (and --target-compid)")


class Discovery:
    """A discovery window kept open after the first vehicle HEARTBEAT while read-only work goes on.

    The pump hands it every autopilot HEARTBEAT it hears (:meth:`note`, any sysid);
    :meth:`settle` listens to the end of the window and refuses several vehicles,
    exactly as :func:`wait_for_vehicle` with ``discover_s`` does, but the time spent
    meanwhile (the pre-flight reads) is not added to it.
    """

    def __init__(self, first: Any, until_s: float) -> None:
        self.heard: dict[tuple[int, int], Any] = {(first.get_srcSystem(), first.get_srcComponent()): first}
        self.until_s = until_s

    def note(self, msg: Any) -> None:
        """A HEARTBEAT heard: remember it if it comes from an autopilot."""
        if msg.type != mavlink.MAV_TYPE_GCS and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
            self.heard[(msg.get_srcSystem(), msg.get_srcComponent())] = msg

    def settle(self, pump: MessagePump) -> None:
        """Listen to the end of the window; InputError if several vehicles were heard."""
        while time.monotonic() < self.until_s:
            pump._recv(self.until_s, frozenset())
        _refuse_several(pump, self.heard)
