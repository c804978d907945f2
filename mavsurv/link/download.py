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
from typing import Any

from mavsurv.errors import LinkTimeout
from mavsurv.link.records import item_from_msg
from mavsurv.mission.items import MavMissionResult, MissionItem

log = logging.getLogger(__name__)

_TYPE_LABEL = {0: "mission", 1: "fence", 2: "rally", 255: "all"}


def download_items(link: Any, mission_type: int, progress: Callable[[int, int], None] | None,
                   phase: str = "download") -> list[MissionItem]:
    """Download one plan type over ``link`` (a VehicleLink); ``phase`` names the step in messages."""
    p = link.params
    op = f"{_TYPE_LABEL[mission_type]} {phase}"
    rt = link._rtt
    link._drain()
    link._conn.mav.mission_request_list_send(**link._ids(), mission_type=mission_type)
    last_send = time.monotonic()
    first: float | None = last_send
    attempt = 0
    rt.progress(last_send)
    while True:
        msg = link._recv(last_send + rt.rto_s(p.timeout_s, attempt), frozenset({"MISSION_COUNT", "MISSION_ACK"}))
        now = time.monotonic()
        if msg is None:
            if rt.given_up(now, p.timeout_s):
                raise LinkTimeout(op, link.address, detail="no MISSION_COUNT" + link._why())
            log.debug("%s: no MISSION_COUNT; re-sending the request", op)
            link._conn.mav.mission_request_list_send(**link._ids(), mission_type=mission_type)
            last_send, first, attempt = now, None, attempt + 1
            rt.resends += 1
            continue
        if msg.mission_type != mission_type:
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type != MavMissionResult.MAV_MISSION_ACCEPTED:
                raise link._rejected(msg.type, op)
            continue
        if first is not None:
            rt.sample(now - first)
        count = msg.count
        break
    items: list[MissionItem] = []
    want = frozenset({"MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"})
    while len(items) < count:
        seq = len(items)
        link._conn.mav.mission_request_int_send(**link._ids(), seq=seq, mission_type=mission_type)
        last_send = time.monotonic()
        first, attempt = last_send, 0
        rt.progress(last_send)
        while True:
            msg = link._recv(last_send + rt.rto_s(p.item_timeout_s, attempt), want)
            now = time.monotonic()
            if msg is None:
                if rt.given_up(now, p.item_timeout_s):
                    raise LinkTimeout(op, link.address, seq=seq,
                                      detail="the vehicle stopped answering" + link._why())
                log.debug("%s: no item %d; re-requesting", op, seq)
                link._conn.mav.mission_request_int_send(**link._ids(), seq=seq, mission_type=mission_type)
                last_send, first, attempt = now, None, attempt + 1
                rt.resends += 1
                continue
            if msg.mission_type != mission_type:
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type != MavMissionResult.MAV_MISSION_ACCEPTED:
                    raise link._rejected(msg.type, op, f"at item {seq}")
                continue
            if msg.seq == seq:
                if first is not None:
                    rt.sample(now - first)
                items.append(item_from_msg(msg))
                if progress is not None:
                    progress(len(items), count)
                break
    link._conn.mav.mission_ack_send(
        **link._ids(), type=MavMissionResult.MAV_MISSION_ACCEPTED, mission_type=mission_type
    )
    return items


__all__ = ["download_items"]
