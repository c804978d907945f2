"""What the link says about messages from other system ids (mavsurv/link/health.py), on real
pymavlink messages packed and parsed as they come off the wire."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from mavsurv.link.health import LinkHealth


def _wire(msg, sysid: int, compid: int = 1):  # type: ignore[no-untyped-def]
    """``msg`` as a receiver parses it after ``sysid``/``compid`` sent it."""
    sender = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    parser = mavlink.MAVLink(None)
    return parser.parse_char(msg.pack(sender))


def test_a_reply_from_another_sysid_is_named():
    health = LinkHealth()
    for _ in range(3):
        health.note(_wire(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0), sysid=3), (2, 1))
    assert health.explain((2, 1)) == ("; 3 mission message(s) came from sysid 3/1, not from the vehicle 2/1 we "
                                      "connected to (another vehicle, or a misrouted link?)")


def test_other_vehicles_mission_telemetry_on_a_shared_radio_is_not_a_misroute():
    health = LinkHealth()
    for sysid in (1, 3):
        health.note(_wire(mavlink.MAVLink_mission_current_message(4), sysid=sysid), (2, 1))
        health.note(_wire(mavlink.MAVLink_mission_item_reached_message(4), sysid=sysid), (2, 1))
    assert health.explain((2, 1)) == ""
    assert not health.foreign
