"""Hand-rolled MAVLink 2 framing for the hot loop of a mission upload (no pymavlink import).

During an upload the vehicle sends one MISSION_REQUEST(_INT) per item and we
answer each with a MISSION_ITEM_INT.  pymavlink builds a full message object
for every frame in and out; on a loopback link that Python overhead is most of
a round trip.  This module does just those two frames by hand:

* :func:`item_payload` packs a MISSION_ITEM_INT payload once per item, before
  the transfer starts (MAVLink 2 trailing-zero truncation included);
* :meth:`Framer.frame` wraps a payload in a MAVLink 2 header with the
  connection's running packet sequence and the X.25 (CRC-16/MCRF4XX) checksum
  seeded with the message's CRC_EXTRA;
* :func:`parse_request` recognises a datagram that is exactly one unsigned
  MISSION_REQUEST_INT (51) or MISSION_REQUEST (40) frame with a valid checksum;
  anything else returns None and goes through pymavlink as usual.

Wire layouts and CRC_EXTRA values are those of MAVLink ``common.xml``; a test
checks every byte against pymavlink's own encoder and decoder.
"""

from __future__ import annotations

import struct
from typing import Any

from mavsurv.mission.items import MissionItem

MAGIC_V2 = 0xFD
MSG_MISSION_REQUEST = 40
MSG_MISSION_REQUEST_INT = 51
MSG_MISSION_ITEM_INT = 73
CRC_EXTRA = {MSG_MISSION_REQUEST: 230, MSG_MISSION_REQUEST_INT: 196, MSG_MISSION_ITEM_INT: 38}
_ITEM_INT = struct.Struct("<ffffiifHHBBBBBB")  # fields ordered by size, as MAVLink puts them on the wire
_REQUEST = struct.Struct("<HBBB")  # seq, target_system, target_component, mission_type
_HEADER = struct.Struct("<BBBBBBBHB")


def _crc_py(data: bytes, crc: int = 0xFFFF) -> int:
    for b in data:
        tmp = (b ^ crc) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


try:  # fastcrc comes with pymavlink >= 2.4.4x; the pure-Python loop is the fallback
    from fastcrc import crc16 as _fastcrc16

    def crc_mcrf4xx(data: bytes, crc: int = 0xFFFF) -> int:
        """CRC-16/MCRF4XX (MAVLink's X.25 checksum) of ``data`` continuing from ``crc``."""
        return int(_fastcrc16.mcrf4xx(bytes(data), crc))
except ImportError:  # pragma: no cover - depends on the environment
    crc_mcrf4xx = _crc_py


class RequestFrame:
    """A parsed MISSION_REQUEST(_INT), with the few accessors of a pymavlink message the link uses.

    A plain slotted class rather than a frozen dataclass: one is built per item in the upload loop.
    """

    __slots__ = (
        "mission_type",
        "msg_type",
        "seq",
        "src_component",
        "src_system",
        "target_component",
        "target_system",
    )

    def __init__(self, msg_type: str, seq: int, target_system: int, target_component: int, mission_type: int,
                 src_system: int, src_component: int) -> None:
        self.msg_type = msg_type
        self.seq = seq
        self.target_system = target_system
        self.target_component = target_component
        self.mission_type = mission_type
        self.src_system = src_system
        self.src_component = src_component

    def get_type(self) -> str:
        """pymavlink-style type name."""
        return self.msg_type

    def get_srcSystem(self) -> int:
        """Sender's sysid."""
        return self.src_system

    def get_srcComponent(self) -> int:
        """Sender's compid."""
        return self.src_component


def item_payload(it: MissionItem, target_system: int, target_component: int) -> bytes:
    """The MISSION_ITEM_INT payload of an item, trailing zero bytes stripped (MAVLink 2)."""
    raw = _ITEM_INT.pack(
        it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.seq, it.command,
        target_system, target_component, it.frame, it.current, it.autocontinue, it.mission_type,
    )
    end = len(raw)
    while end > 1 and raw[end - 1] == 0:
        end -= 1
    return raw[:end]


class Framer:
    """Frames payloads with the sequence counter and identity of a pymavlink ``MAVLink`` object."""

    def __init__(self, mav: Any) -> None:
        self._mav = mav

    def frame(self, msg_id: int, payload: bytes) -> bytes:
        """One MAVLink 2 frame (unsigned) carrying ``payload``; advances the packet sequence."""
        mav = self._mav
        header = _HEADER.pack(MAGIC_V2, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                              msg_id & 0xFFFF, msg_id >> 16)
        body = header[1:] + payload
        crc = crc_mcrf4xx(bytes((CRC_EXTRA[msg_id],)), crc_mcrf4xx(body))
        mav.seq = (mav.seq + 1) % 256
        return header + payload + struct.pack("<H", crc)


def parse_request(data: bytes) -> RequestFrame | None:
    """A datagram holding exactly one valid unsigned MISSION_REQUEST(_INT) frame, else None."""
    n = len(data)
    if n < 12 or data[0] != MAGIC_V2 or data[2] != 0:
        return None
    plen = data[1]
    if n != 12 + plen or plen > _REQUEST.size:
        return None
    msg_id = data[7] | (data[8] << 8) | (data[9] << 16)
    if msg_id == MSG_MISSION_REQUEST_INT:
        kind = "MISSION_REQUEST_INT"
    elif msg_id == MSG_MISSION_REQUEST:
        kind = "MISSION_REQUEST"
    else:
        return None
    crc = crc_mcrf4xx(bytes((CRC_EXTRA[msg_id],)), crc_mcrf4xx(data[1:10 + plen]))
    if crc != data[10 + plen] | (data[11 + plen] << 8):
        return None
    payload = bytes(data[10:10 + plen]) + bytes(_REQUEST.size - plen)  # undo zero truncation
    seq, ts, tc, mtype = _REQUEST.unpack(payload)
    return RequestFrame(kind, seq, ts, tc, mtype, data[5], data[6])
