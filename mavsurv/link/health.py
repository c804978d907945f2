"""What the link noticed about the vehicle, to explain a failure: replies from another system id,
a reboot (its boot time went back), a heartbeat gap.

:class:`LinkHealth` is fed every message the pump reads (:meth:`LinkHealth.note`);
:meth:`LinkHealth.explain` turns what it saw into a clause for an error message,
so that a timeout says *why* the vehicle seemed silent when the link can tell.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

#: A boot time going back by more than this (ms) is a reboot, not reordering.
_REBOOT_JUMP_MS = 1000


class LinkHealth:
    """Observations on one vehicle link (see the module docstring)."""

    def __init__(self) -> None:
        self.foreign: Counter[tuple[int, int]] = Counter()
        self.reboots = 0
        self.last_boot_ms: int | None = None
        self.last_heartbeat_s: float | None = None
        self._reboot_note = ""

    def note(self, msg: Any, target: tuple[int, int]) -> None:
        """Record one message (any source) for the vehicle ``target`` = (sysid, compid); cheap."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.get_type()
        if target[0] and src != target:
            # a mission-protocol message from another system (a reply, addressed: it has a target);
            # MISSION_CURRENT and MISSION_ITEM_REACHED are every vehicle's broadcast telemetry, which
            # the other vehicles behind one mesh radio send all the time: not a misrouted reply
            if kind.startswith("MISSION_") and hasattr(msg, "target_system"):
                self.foreign[src] += 1
            return
        if kind == "HEARTBEAT":
            self.last_heartbeat_s = time.monotonic()
        boot = getattr(msg, "time_boot_ms", None)
        if isinstance(boot, int):
            if self.last_boot_ms is not None and boot + _REBOOT_JUMP_MS < self.last_boot_ms:
                self.reboots += 1
                self._reboot_note = (f"the vehicle rebooted (its boot time went back from "
                                     f"{self.last_boot_ms / 1000:.1f} s to {boot / 1000:.1f} s)")
            self.last_boot_ms = boot

    def explain(self, target: tuple[int, int]) -> str:
        """``; mission replies came from sysid 2/1 ...`` or "" when nothing was noticed."""
        parts = []
        if self.foreign:
            (sysid, compid), n = self.foreign.most_common(1)[0]
            parts.append(f"{n} mission message(s) came from sysid {sysid}/{compid}, not from the vehicle "
                         f"{target[0]}/{target[1]} we connected to (another vehicle, or a misrouted link?)")
        if self.last_heartbeat_s is not None:
            gap = time.monotonic() - self.last_heartbeat_s
            if gap > 2.5:
                parts.append(f"no HEARTBEAT for {gap:.1f} s (rebooting, or the link is down?)")
        if self._reboot_note:
            parts.append(self._reboot_note)
        return "".join(f"; {p}" for p in parts)


__all__ = ["LinkHealth"]
