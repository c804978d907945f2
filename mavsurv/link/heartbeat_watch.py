"""Which vehicles of a fleet went silent: HEARTBEAT gaps longer than a timeout (issue 19, item 5).

A vehicle sends a HEARTBEAT once a second (PX4 and ArduPilot alike; the emulator once a
real second whatever its speed-up), so a gap of a few seconds means the link to it, or
the vehicle, is gone.  :class:`HeartbeatTracker` is the pure rule (wall-clock times are
passed in); :class:`HeartbeatWatch` runs it over a :class:`~mavsurv.link.monitor.Monitor`
(read-only: it sends nothing but our GCS heartbeat) and calls ``on_lost(sysid, silent_s)``
once per loss from its own thread.  A vehicle heard again is forgotten as lost and
``on_back(sysid)`` is told; a later silence is a new loss.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Iterable

from mavsurv.link.address import Address
from mavsurv.link.monitor import Monitor, Telemetry

#: Seconds without a HEARTBEAT after which a vehicle counts as lost, by default.
DEFAULT_HEARTBEAT_TIMEOUT_S = 5.0


class HeartbeatTracker:
    """The last HEARTBEAT of each vehicle, and which ones are silent for longer than ``timeout_s``.

    Args:
        timeout_s: silence (s) that counts as a loss.
        expected: system ids expected on the link; one never heard counts from ``started_s``.
        started_s: when the watch started (the clock of the times given to :meth:`note`).
    """

    def __init__(self, timeout_s: float, expected: Iterable[int] = (), started_s: float = 0.0) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"timeout_s={timeout_s} not understood (a time > 0).")
        self.timeout_s = timeout_s
        self._last: dict[int, float] = dict.fromkeys(expected, started_s)
        self._lost: set[int] = set()

    def note(self, sysid: int, now_s: float) -> bool:
        """A HEARTBEAT from ``sysid`` at ``now_s``; True if it had counted as lost (it is back)."""
        self._last[sysid] = max(now_s, self._last.get(sysid, now_s))
        if sysid in self._lost:
            self._lost.discard(sysid)
            return True
        return False

    def newly_lost(self, now_s: float) -> list[tuple[int, float]]:
        """Vehicles silent for more than ``timeout_s`` not reported yet: (sysid, silent_s), sysid order."""
        out = []
        for sid, last in sorted(self._last.items()):
            silent = now_s - last
            if sid not in self._lost and silent > self.timeout_s:
                self._lost.add(sid)
                out.append((sid, silent))
        return out

    @property
    def lost(self) -> frozenset[int]:
        """The vehicles that count as lost now."""
        return frozenset(self._lost)

    @property
    def heard(self) -> frozenset[int]:
        """Every vehicle heard or expected."""
        return frozenset(self._last)


class HeartbeatWatch:
    """Watch every vehicle on ``address`` and report each one whose HEARTBEAT stops for ``timeout_s``.

    Args:
        address: the fleet's link (a mesh radio, or one of several ports: one watch each).
        on_lost: called with (sysid, silent_s) in the watch's thread, once per loss.
        timeout_s: silence that counts as a loss.
        expected: system ids that must be heard (one never heard is lost after ``timeout_s``).
        on_back: called with a sysid heard again after its loss.
        poll_s: how often silence is checked.
    """

    def __init__(self, address: Address, on_lost: Callable[[int, float], None], *,
                 timeout_s: float = DEFAULT_HEARTBEAT_TIMEOUT_S, expected: Iterable[int] = (),
                 on_back: Callable[[int], None] | None = None, poll_s: float = 0.1) -> None:
        self.tracker = HeartbeatTracker(timeout_s, expected, started_s=time.monotonic())
        self._on_lost = on_lost
        self._on_back = on_back
        self._poll_s = poll_s
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._monitor = Monitor(address, self._telemetry)
        self._thread = threading.Thread(target=self._run, name="mavsurv-heartbeat-watch", daemon=True)

    def _telemetry(self, rec: Telemetry) -> None:
        if not rec.heartbeat:
            return
        with self._lock:
            back = self.tracker.note(rec.sysid, rec.time_s)
        if back and self._on_back is not None:
            self._on_back(rec.sysid)

    def _run(self) -> None:
        while not self._stop.wait(self._poll_s):
            with self._lock:
                lost = self.tracker.newly_lost(time.monotonic())
            for sid, silent in lost:
                self._on_lost(sid, silent)

    def start(self) -> HeartbeatWatch:
        """Start listening and checking."""
        self._monitor.start()
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop checking and close the link."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        with contextlib.suppress(OSError):
            self._monitor.close()

    def __enter__(self) -> HeartbeatWatch:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
