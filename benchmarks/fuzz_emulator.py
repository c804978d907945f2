"""Fuzz the emulator's MAVLink handling: random datagrams, mutated valid frames, valid frames out of order.

The datagrams go straight into the emulator's dispatcher (the code behind its UDP
socket, without the socket: 100k inputs in minutes).  Nothing may raise out of
it; every frame that does not parse must be counted in ``parse_errors`` (the
snapshot and the log show it); afterwards a clean upload from a fresh peer must
still store exactly what was sent.

    python benchmarks/fuzz_emulator.py --count 100000 [--seed 0]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).parent))
from fuzz_common import cli, mutate_frame, run

from mavsurv.emulator import Emulator
from mavsurv.emulator.hardened import HardenedDispatcher
from mavsurv.mission.items import MavCmd, MissionItem, deg_to_e7
from mavsurv.wire.dialect import mavlink

_GCS = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)


def _pack(msg: Any) -> bytes:
    return bytes(msg.pack(_GCS))


def upload_frames(n: int = 4) -> list[bytes]:
    """The frames of a valid n-item upload: MISSION_COUNT then the items."""
    items = [MissionItem(seq=i, command=MavCmd.NAV_WAYPOINT, x=deg_to_e7(47.3977 + i * 1e-4),
                         y=deg_to_e7(8.5456), z=20.0, param4=math.nan) for i in range(n)]
    return [_pack(mavlink.MAVLink_mission_count_message(1, 1, n, 0))] + [
        _pack(mavlink.MAVLink_mission_item_int_message(1, 1, **it.wire_fields())) for it in items]


VALID = [
    *upload_frames(),
    _pack(mavlink.MAVLink_mission_request_list_message(1, 1, 0)),
    _pack(mavlink.MAVLink_mission_request_int_message(1, 1, 0, 0)),
    _pack(mavlink.MAVLink_mission_ack_message(1, 1, 0, 0)),
    _pack(mavlink.MAVLink_mission_clear_all_message(1, 1, 255)),
    _pack(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)),
    _pack(mavlink.MAVLink_command_long_message(1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0)),
    _pack(mavlink.MAVLink_set_mode_message(1, 1, 4)),
    _pack(mavlink.MAVLink_param_set_message(1, 1, b"MPC_XY_CRUISE", 5.0, 9)),
    _pack(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)),
    _pack(mavlink.MAVLink_setup_signing_message(1, 1, [0] * 32, 0)),
]


STRATEGY = st.one_of(
    st.binary(max_size=300).map(lambda b: [b]),
    st.builds(lambda f, e, c: [mutate_frame(f, e, c)], st.sampled_from(VALID),
              st.lists(st.tuples(st.integers(0, 300), st.integers(0, 255)), max_size=4), st.integers(0, 8)),
    st.permutations(VALID[:5]),
    st.lists(st.sampled_from(VALID), min_size=1, max_size=6).map(lambda fs: [b"".join(fs)]),
)


class Harness:
    """An emulator not bound to a socket, its dispatcher fed directly."""

    def __init__(self) -> None:
        self.emu = Emulator(speedup=10)
        self.emu.dispatcher = HardenedDispatcher(self.emu, key=None, modes=None)
        self.n = 0

    def __call__(self, datagrams: list[bytes]) -> None:
        emu, d = self.emu, self.emu.dispatcher
        assert d is not None
        self.n += 1
        peer = ("10.0.0.1", 1000 + self.n % 7)
        for data in datagrams:
            d.datagram(data, peer, 1000.0 + self.n * 0.01)
        d.replies(emu.server.tick(1000.0 + self.n * 0.01))
        emu.drain_events()
        emu.faults_out.pop_ready(math.inf)  # what it would have sent: dropped

    def check_still_works(self) -> bool:
        """A clean upload from a new peer stores exactly its items."""
        emu, d = self.emu, self.emu.dispatcher
        assert d is not None
        t = 5000.0
        emu.server._upload = None  # a fuzzed upload may still hold the lock; ours starts after its timeout
        for f in upload_frames(4):
            d.datagram(f, ("10.0.0.9", 9), t)
        stored = emu.mission(0)
        return len(stored) == 4 and [it.x for it in stored] == [deg_to_e7(47.3977 + i * 1e-4) for i in range(4)]


def main() -> int:
    a = cli(__doc__.split("\n", 1)[0])
    h = Harness()
    res = run(h, STRATEGY, a.count, a.seed)
    res.update(parse_errors=h.emu.parse_errors, handler_errors=h.emu.errors,
               snapshot_parse_errors=h.emu.snapshot().parse_errors, still_works=h.check_still_works())
    print(f"fuzz_emulator: {res}")
    return 0 if res["crashes"] == 0 and res["still_works"] else 1


if __name__ == "__main__":
    sys.exit(main())
