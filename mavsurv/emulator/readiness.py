"""A freshly booted autopilot: not ready to arm, a new mission not startable at once, chunked
STATUSTEXT, and PX4's UDP link that locks onto its first peer.

All opt-in (the defaults keep an emulator that is ready at once), so each test
says which part of a real boot it plays:

* ``prearm_s``: arming is refused with ``MAV_RESULT_TEMPORARILY_REJECTED`` for this
  long after start, with the autopilot's reason as STATUSTEXT — PX4's
  "Arming denied: Resolve system health failures first" (51 characters, so it
  goes out in two chunks), ArduPilot's "PreArm: ..." — and SYS_STATUS reports
  the pre-arm check (``MAV_SYS_STATUS_PREARM_CHECK``) present but not healthy.
  Real PX4 accepts arming ~35–38 s after boot, ArduCopter ~40–45 s (both measured on SITL, facts §1.6b).
* ``mission_settle_s``: PX4 only, MISSION_START is DENIED and DO_SET_MODE
  AUTO.MISSION TEMPORARILY_REJECTED for this long after the final MISSION_ACK of an
  upload ("Mission start denied! No valid mission"; measured: denied 20 ms after
  the ACK, accepted from 100 ms, facts §1.6b).
* ``udp_lock``: each PX4 UDP link sends only to the first peer that ever sent to
  it (facts §1.6b); by default on for the PX4 flavour when it is given a
  ``remote`` to send to (``mavsurv emulate --udp``, PX4 SITL's style), off otherwise.

STATUSTEXT longer than 50 characters is split into 50-character chunks sharing
one non-zero ``id`` and counting up in ``chunk_seq`` (MAVLink 2 STATUSTEXT, as
PX4 and ArduPilot send it), for both flavours.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from mavsurv.emulator.nav_state import DENIED, TEMPORARILY_REJECTED
from mavsurv.wire.dialect import mavlink

#: PX4's refusal before its health checks pass (PX4 v1.15.4 SITL, facts §1.6b; the trailing tab is PX4's).
PX4_ARM_DENIED = "Arming denied: Resolve system health failures first\t"
#: ArduPilot's pre-arm refusal (its texts start "PreArm: ").
ARDUPILOT_ARM_DENIED = "PreArm: system not ready"
#: PX4's refusal of a mission not yet marked valid (facts §1.6b).
PX4_START_DENIED = "Mission start denied! No valid mission"
#: How long PX4 takes to mark a new mission valid (facts §1.6b: refused at 20 ms, accepted from 100 ms).
PX4_MISSION_SETTLE_S = 0.1
#: Bytes of text in one STATUSTEXT (common.xml STATUSTEXT.text is char[50]).
CHUNK = 50

_CMD_ARM = 400
_CMD_DO_SET_MODE = 176
_CMD_MISSION_START = 300
_PX4_AUTO, _PX4_AUTO_MISSION = 4, 4
Addr = tuple[str, int]


def statustext_messages(text: str, severity: int, text_id: int) -> list[mavlink.MAVLink_message]:
    """``text`` as STATUSTEXT messages: one (id 0) if it fits, else 50-character chunks with ``text_id``."""
    data = text.encode("utf-8", "replace")
    if len(data) <= CHUNK:
        return [mavlink.MAVLink_statustext_message(severity=severity, text=data, id=0, chunk_seq=0)]
    chunks = [data[i:i + CHUNK] for i in range(0, len(data), CHUNK)]
    return [mavlink.MAVLink_statustext_message(severity=severity, text=c, id=text_id, chunk_seq=k)
            for k, c in enumerate(chunks)]


@dataclass(slots=True)
class Readiness:
    """The boot state of one emulated vehicle (see the module docstring).

    Args:
        flavour: "px4" or "ardupilot".
        prearm_s: refuse arming for this long after :meth:`start` (real seconds).
        mission_settle_s: PX4: refuse starting a new mission for this long after its final ACK.
        udp_lock: send only to the first peer ever heard.
    """

    flavour: str
    prearm_s: float = 0.0
    mission_settle_s: float = 0.0
    udp_lock: bool = False
    t0_s: float = 0.0
    locked: Addr | None = None
    _ids: Iterator[int] = field(default_factory=lambda: itertools.cycle(range(1, 65536)))

    def __post_init__(self) -> None:
        for name in ("prearm_s", "mission_settle_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}={v} not understood.")

    def start(self, now_s: float | None = None) -> None:
        """The vehicle boots now."""
        self.t0_s = time.monotonic() if now_s is None else now_s
        self.locked = None

    def prearm_ok(self, now_s: float | None = None) -> bool:
        """Whether the vehicle would accept arming now."""
        return (time.monotonic() if now_s is None else now_s) - self.t0_s >= self.prearm_s

    def next_text_id(self) -> int:
        """A fresh STATUSTEXT id for a chunked text."""
        return next(self._ids)

    def refusal(self, command: int, p: tuple[float, ...], *, now_s: float,
                mission_stored_s: float) -> tuple[int, str] | None:
        """``(MAV_RESULT, STATUSTEXT)`` when a booting vehicle refuses ``command`` now, else None."""
        if command == _CMD_ARM and p[0] == 1.0 and not self.prearm_ok(now_s):
            return TEMPORARILY_REJECTED, PX4_ARM_DENIED if self.flavour == "px4" else ARDUPILOT_ARM_DENIED
        if self.flavour != "px4" or now_s - mission_stored_s >= self.mission_settle_s:
            return None
        if command == _CMD_MISSION_START:
            return DENIED, PX4_START_DENIED
        if command == _CMD_DO_SET_MODE and p[1] == _PX4_AUTO and p[2] == _PX4_AUTO_MISSION:
            return TEMPORARILY_REJECTED, PX4_START_DENIED
        return None

    def heard(self, addr: Addr) -> None:
        """A datagram came from ``addr``: with the lock, the first one ever becomes the only peer."""
        if self.udp_lock and self.locked is None:
            self.locked = addr

    def targets(self, addr: Addr | None, peers: Iterable[Addr]) -> list[Addr]:
        """Where a message goes: ``addr`` (None: every peer), or only the locked peer."""
        if self.locked is not None:
            return [self.locked]
        return [addr] if addr is not None else list(peers)


__all__ = ["PX4_ARM_DENIED", "PX4_MISSION_SETTLE_S", "PX4_START_DENIED", "Readiness", "statustext_messages"]
