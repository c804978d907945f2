"""The download side of the mission protocol for :class:`~mavsurv.link.vehicle_link.VehicleLink`.

MISSION_REQUEST_LIST -> MISSION_COUNT, one MISSION_REQUEST_INT per item, then our
MISSION_ACK (devguide, facts §1.2).  Re-sends follow the link's
:class:`~mavsurv.link.retransmit.Retransmit`; errors name the phase (a plain
"download", or the "read-back" that verifies an upload).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from functools import partial
from typing import Any

from mavsurv.errors import LinkTimeout
from mavsurv.link.records import item_from_msg
from mavsurv.mission.items import MavMissionResult, MissionItem

log = logging.getLogger(__name__)

_TYPE_LABEL = {0: "mission", 1: "fence", 2: "rally", 255: "all"}


def _exchange(link: Any, mission_type: int, op: str, send: Callable[[], None], wait_s: float,
              want: frozenset[str], accept: Callable[[Any], bool], *, seq: int | None, silent: str) -> Any:
    """Send, then wait for the answer ``accept`` takes, re-sending on the link's adaptive timer.

    Messages of another mission type and accepting MISSION_ACKs are skipped; an error
    MISSION_ACK is raised as the vehicle's refusal.  Giving up raises :class:`LinkTimeout`.
    """
    rt = link._rtt
    send()
    last_send = time.monotonic()
    first: float | None = last_send  # an RTT sample only from an answer to a first send
    attempt = 0
    rt.progress(last_send)
    while True:
        msg = link._recv(last_send + rt.rto_s(wait_s, attempt), want)
        now = time.monotonic()
        if msg is None:
            if rt.given_up(now, wait_s):
                raise LinkTimeout(op, link.address, seq=seq, detail=silent + link._why())
            log.debug("%s: no answer (%s); re-sending", op, "count" if seq is None else f"item {seq}")
            send()
            last_send, first, attempt = now, None, attempt + 1
            rt.resends += 1
            continue
        if msg.mission_type != mission_type:
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type != MavMissionResult.MAV_MISSION_ACCEPTED:
                raise link._rejected(msg.type, op, *(() if seq is None else (f"at item {seq}",)))
            continue
        if accept(msg):
            if first is not None:
                rt.sample(now - first)
            return msg


def _is_item(seq: int, msg: Any) -> bool:
    return bool(msg.seq == seq)


def download_items(link: Any, mission_type: int, progress: Callable[[int, int], None] | None,
                   phase: str = "download") -> list[MissionItem]:
    """Download one plan type over ``link`` (a VehicleLink); ``phase`` names the step in messages."""
    link.settle_discovery()  # several vehicles on the link: refused before anything is read from one
    p = link.params
    op = f"{_TYPE_LABEL[mission_type]} {phase}"
    ids = link._ids()
    link._drain()
    count_msg = _exchange(
        link, mission_type, op,
        lambda: link._conn.mav.mission_request_list_send(**ids, mission_type=mission_type),
        p.timeout_s, frozenset({"MISSION_COUNT", "MISSION_ACK"}), lambda m: True,
        seq=None, silent="no MISSION_COUNT",
    )
    count = count_msg.count
    items: list[MissionItem] = []
    want = frozenset({"MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"})
    while len(items) < count:
        seq = len(items)
        msg = _exchange(
            link, mission_type, op,
            partial(link._conn.mav.mission_request_int_send, **ids, seq=seq, mission_type=mission_type),
            p.item_timeout_s, want, partial(_is_item, seq),
            seq=seq, silent="the vehicle stopped answering",
        )
        items.append(item_from_msg(msg))
        if progress is not None:
            progress(len(items), count)
    link._conn.mav.mission_ack_send(
        **link._ids(), type=MavMissionResult.MAV_MISSION_ACCEPTED, mission_type=mission_type
    )
    return items


__all__ = ["download_items"]
