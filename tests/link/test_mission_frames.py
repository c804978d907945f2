"""The hand-rolled MISSION_ITEM_INT / MISSION_REQUEST(_INT) frames, byte for byte against pymavlink."""

from __future__ import annotations

import math

import pytest

from mavsurv.mission.items import MavCmd, MavFrame, MissionItem
from mavsurv.wire import frames
from mavsurv.wire.dialect import mavlink


def _mav(seq: int = 0):
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.seq = seq
    return mav


ITEMS = [
    MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=473977420, y=85455940, z=30.0, param4=math.nan),
    MissionItem(seq=7, command=MavCmd.NAV_WAYPOINT, param1=5.0, param2=2.5, x=-335000001, y=-1799999999, z=12.25),
    MissionItem(seq=300, command=MavCmd.DO_JUMP, frame=MavFrame.MISSION, param1=3.0, param2=-1.0, x=0, y=0, z=0.0),
    MissionItem(seq=1, command=MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, frame=MavFrame.GLOBAL_INT, param1=4.0,
                x=1, y=2, mission_type=1),
    MissionItem(seq=0, command=0, frame=0, autocontinue=0, x=0, y=0, z=0.0),  # all zero: truncated to 1 byte
]


@pytest.mark.parametrize("item", ITEMS)
@pytest.mark.parametrize("packet_seq", [0, 200, 255])
def test_item_frame_equals_pymavlink(item: MissionItem, packet_seq: int) -> None:
    ref_mav, our_mav = _mav(packet_seq), _mav(packet_seq)
    msg = ref_mav.mission_item_int_encode(1, 1, item.seq, item.frame, item.command, item.current,
                                          item.autocontinue, item.param1, item.param2, item.param3,
                                          item.param4, item.x, item.y, item.z, item.mission_type)
    expected = msg.pack(ref_mav)
    got = frames.Framer(our_mav).frame(frames.MSG_MISSION_ITEM_INT, frames.item_payload(item, 1, 1))
    assert got == expected
    assert our_mav.seq == (packet_seq + 1) % 256
    # and pymavlink decodes ours to the same fields
    back = _mav().parse_buffer(got)[0]
    assert (back.seq, back.command, back.x, back.y, back.mission_type) == (item.seq, item.command, item.x, item.y,
                                                                            item.mission_type)


@pytest.mark.parametrize("legacy", [False, True])
@pytest.mark.parametrize(("seq", "mission_type"), [(0, 0), (5, 0), (0, 1), (65535, 2)])
def test_request_parse_matches_pymavlink(legacy: bool, seq: int, mission_type: int) -> None:
    vehicle = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    if legacy:
        buf = vehicle.mission_request_encode(255, 190, seq, mission_type).pack(vehicle)
    else:
        buf = vehicle.mission_request_int_encode(255, 190, seq, mission_type).pack(vehicle)
    req = frames.parse_request(buf)
    assert req is not None
    assert req.get_type() == ("MISSION_REQUEST" if legacy else "MISSION_REQUEST_INT")
    assert (req.seq, req.mission_type, req.target_system, req.target_component) == (seq, mission_type, 255, 190)
    assert (req.get_srcSystem(), req.get_srcComponent()) == (1, 1)
    # a corrupted checksum, a second frame in the datagram, or another message: left to pymavlink
    assert frames.parse_request(buf[:-1] + bytes([buf[-1] ^ 1])) is None
    assert frames.parse_request(buf + buf) is None
    ack = vehicle.mission_ack_encode(255, 190, 0, 0).pack(vehicle)
    assert frames.parse_request(ack) is None


def test_crc_fallback_agrees() -> None:
    data = bytes(range(200))
    assert frames._crc_py(data) == frames.crc_mcrf4xx(data)
    assert frames._crc_py(b"123456789") == 0x6F91  # CRC-16/MCRF4XX check value
