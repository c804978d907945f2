"""Fuzz the link's receive path against a hostile vehicle: what mavsurv reads must never crash it.

A hostile "vehicle" (a raw UDP socket) sends random datagrams, mutated valid
frames (heartbeats, item requests, items, ACKs, status texts) and valid frames
from the wrong system id to a :class:`~mavsurv.link.vehicle_link.VehicleLink`,
which reads them through its real receive path (pump, hand-rolled request parser,
message acceptance, link health, item conversion).  Only
:class:`~mavsurv.errors.MavsurvError` may come out.

    python benchmarks/fuzz_link.py --count 100000 [--seed 0]
"""

from __future__ import annotations

import socket
import sys
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).parent))
from fuzz_common import cli, mutate_frame, run

from mavsurv.errors import MavsurvError
from mavsurv.link.records import LinkParams, item_from_msg
from mavsurv.link.vehicle_link import VehicleLink
from mavsurv.wire import frames
from mavsurv.wire.dialect import mavlink, mavutil

_V = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
_W = mavlink.MAVLink(None, srcSystem=2, srcComponent=1)


def _p(msg: Any, who: Any = _V) -> bytes:
    return bytes(msg.pack(who))


VALID = [
    _p(mavlink.MAVLink_heartbeat_message(2, 12, 81, 0, 3, 3)),
    _p(mavlink.MAVLink_mission_request_int_message(255, 190, 3, 0)),
    _p(mavlink.MAVLink_mission_request_message(255, 190, 65535, 1)),
    _p(mavlink.MAVLink_mission_item_int_message(255, 190, 0, 6, 16, 0, 1, 0, 2, 0, float("nan"),
                                                473977420, 85455940, 20.0, 0)),
    _p(mavlink.MAVLink_mission_item_message(255, 190, 1, 3, 16, 0, 1, 0, 0, 0, 0, 1e30, -1e30, 5.0, 0)),
    _p(mavlink.MAVLink_mission_ack_message(255, 190, 14, 0)),
    _p(mavlink.MAVLink_mission_count_message(255, 190, 65535, 0)),
    _p(mavlink.MAVLink_statustext_message(4, b"PreArm: \xff\xfe bad")),
    _p(mavlink.MAVLink_command_ack_message(400, 4, 0, 0, 255, 190)),
    _p(mavlink.MAVLink_global_position_int_message(4_000_000_000, 0, 0, 0, 0, 0, 0, 0, 0)),
    _p(mavlink.MAVLink_mission_request_int_message(255, 190, 3, 0), _W),
]


STRATEGY = st.one_of(
    st.binary(max_size=280),
    st.builds(mutate_frame, st.sampled_from(VALID), st.lists(st.tuples(st.integers(0, 300), st.integers(0, 255)),
                                                       max_size=4), st.integers(0, 8)),
    st.lists(st.sampled_from(VALID), min_size=1, max_size=5).map(b"".join),
)


class Harness:
    """A link connected to a hostile socket (its vehicle is sysid 1/1)."""

    def __init__(self) -> None:
        self.vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle.bind(("127.0.0.1", 0))
        port = self.vehicle.getsockname()[1]
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
        self.link = VehicleLink(conn, f"udp 127.0.0.1:{port}", LinkParams())
        self.link.target_system, self.link.target_component = 1, 1
        conn.mav.heartbeat_send(6, 8, 0, 0, 4)
        _, self.link_addr = self.vehicle.recvfrom(4096)
        self.clean_refusals = 0

    def __call__(self, data: bytes) -> None:
        link = self.link
        self.vehicle.sendto(data, self.link_addr)
        frames.parse_request(data)  # the hand-rolled parser on its own
        try:
            link._drain()
            for msg in list(link._latest.values()):
                if msg.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM"):
                    item_from_msg(msg)
            link.health.explain((1, 1))
        except MavsurvError:
            self.clean_refusals += 1
        link._latest.clear()

    def close(self) -> None:
        self.link.close()
        self.vehicle.close()


def main() -> int:
    a = cli(__doc__.split("\n", 1)[0])
    h = Harness()
    try:
        res = run(h, STRATEGY, a.count, a.seed)
    finally:
        h.close()
    res["clean_refusals"] = h.clean_refusals
    print(f"fuzz_link: {res}")
    return 0 if res["crashes"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
