"""Radio link profiles: latency, jitter, bandwidth, random and burst loss, duplication, reordering.

A :class:`RadioLine` stands for one direction of a radio link.  Pure apart from
the clock passed in: :meth:`RadioLine.push` files a datagram with its release
time, :meth:`RadioLine.pop_ready` hands back those due.  One datagram's way:

1. serialisation: bytes queue behind the ones sent before and leave at
   ``bandwidth_bps`` (``bits_per_byte`` bits each: 10 for a UART's 8N1 framing);
2. loss after it used its air time: independent (``loss``) or in bursts
   (``burst_loss``, a Gilbert–Elliott two-state chain in continuous time: every
   frame sent while it is in the bad state is lost; it spends ``burst_loss`` of
   the time there, in fades of ``burst_s`` seconds on average — in time, not in
   frames, so a direction that sends little is not stuck in a fade for seconds);
3. latency plus jitter (uniform in ``[0, jitter_s]``), first in first out like a
   real radio's queue, unless the frame is picked for reordering
   (``reorder``: held back by an extra 5–30 ms so later ones overtake it);
4. duplication (``duplicate``): delivered twice.

A seeded ``numpy.random.Generator`` makes a run's pattern reproducible for the
same sequence of pushes.  The figures of the named presets (:data:`PRESETS`) and
their sources are in ``docs/reliability.md``.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Hashable
from dataclasses import dataclass, fields, replace

import numpy as np

#: Extra delay given to a frame picked for reordering, so later frames overtake it.
REORDER_DELAY_S = (0.005, 0.03)


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkProfile:
    """The figures of one direction of a link (both directions get the same).

    Args:
        latency_s: one-way latency added to every datagram.
        jitter_s: extra latency, uniform in [0, jitter_s]; order is kept (a FIFO queue).
        bandwidth_bps: serialisation rate in bits per second; 0 = unlimited.
        bits_per_byte: bits on the line per byte (8; 10 for a UART with 8N1 framing).
        loss: probability that a datagram is lost (independently).
        burst_loss: share of datagrams lost in bursts (Gilbert–Elliott bad state).
        burst_s: mean duration of a burst (a fade), seconds.
        duplicate: probability that a datagram is delivered twice.
        reorder: probability that a datagram is held back so later ones overtake it.
        queue_s: most backlog (seconds of serialisation) the sender queues; frames beyond are dropped.
    """

    latency_s: float = 0.0
    jitter_s: float = 0.0
    bandwidth_bps: float = 0.0
    bits_per_byte: int = 8
    loss: float = 0.0
    burst_loss: float = 0.0
    burst_s: float = 0.1
    duplicate: float = 0.0
    reorder: float = 0.0
    queue_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("loss", "burst_loss", "duplicate", "reorder"):
            p = getattr(self, name)
            if not (math.isfinite(p) and 0.0 <= p < 1.0):
                raise ValueError(f"{name}={p} not understood (a probability in [0, 1)).")
        for name in ("latency_s", "jitter_s", "bandwidth_bps"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}={v} not understood (>= 0).")
        if self.latency_s > 10 or self.jitter_s > 10:
            raise ValueError(f"latency_s={self.latency_s}, jitter_s={self.jitter_s} not understood (<= 10 s).")
        if not (math.isfinite(self.burst_s) and 0.001 <= self.burst_s <= 60):
            raise ValueError(f"burst_s={self.burst_s} not understood (0.001 .. 60 s).")
        if self.bits_per_byte not in (8, 9, 10, 11):
            raise ValueError(f"bits_per_byte={self.bits_per_byte} not understood (8 .. 11).")
        if not (math.isfinite(self.queue_s) and self.queue_s > 0):
            raise ValueError(f"queue_s={self.queue_s} not understood (> 0).")

    @property
    def transparent(self) -> bool:
        """No effect at all: datagrams pass straight through."""
        return not (self.latency_s or self.jitter_s or self.bandwidth_bps or self.loss or self.burst_loss
                    or self.duplicate or self.reorder)

    def describe(self) -> str:
        """``latency 30 ms, jitter 10 ms, 57600 bit/s, burst loss 10 %`` (only what is set)."""
        parts = []
        if self.latency_s:
            parts.append(f"latency {self.latency_s * 1000:g} ms")
        if self.jitter_s:
            parts.append(f"jitter {self.jitter_s * 1000:g} ms")
        if self.bandwidth_bps:
            parts.append(f"{self.bandwidth_bps:g} bit/s")
        for name in ("loss", "burst_loss", "duplicate", "reorder"):
            v = getattr(self, name)
            if v:
                parts.append(f"{name.replace('_', ' ')} {v * 100:g} %")
        return ", ".join(parts) or "transparent"

    def serialisation_s(self, n_bytes: int) -> float:
        """Time to put ``n_bytes`` on the line at this bandwidth (0 when unlimited)."""
        return n_bytes * self.bits_per_byte / self.bandwidth_bps if self.bandwidth_bps else 0.0

    def with_(self, **changes: float) -> LinkProfile:
        """A copy with some figures changed (options given on top of a preset)."""
        return replace(self, **changes)  # type: ignore[arg-type]


#: Named presets (``mavsurv emulate --link NAME``); figures and sources in docs/reliability.md.
PRESETS: dict[str, LinkProfile] = {
    # SiK telemetry radio at its default SERIAL_SPEED 57 (57,600 bit/s UART, 8N1 => 10 bits a byte)
    # and AIR_SPEED 64 (64 kbit/s): the UART is the narrower pipe.  Half-duplex TDM adds tens of ms.
    "sik-57600": LinkProfile(latency_s=0.030, jitter_s=0.010, bandwidth_bps=57_600, bits_per_byte=10,
                             queue_s=1.0),
    # A cellular (LTE) modem link through the internet.
    "lte": LinkProfile(latency_s=0.040, jitter_s=0.015, bandwidth_bps=5_000_000, loss=0.005),
    # A local Wi-Fi link (802.11n class).
    "wifi": LinkProfile(latency_s=0.002, jitter_s=0.003, bandwidth_bps=20_000_000, loss=0.01),
}

PROFILE_FIELDS = tuple(f.name for f in fields(LinkProfile))


def profile(name: str | None = None, **overrides: float | None) -> LinkProfile:
    """A preset (or the transparent profile) with the given figures on top (None = keep)."""
    if name is not None and name not in PRESETS:
        raise ValueError(f"link profile {name!r} not understood ({', '.join(PRESETS)}).")
    base = PRESETS[name] if name is not None else LinkProfile()
    given = {k: v for k, v in overrides.items() if v is not None}
    unknown = set(given) - set(PROFILE_FIELDS)
    if unknown:
        raise ValueError(f"link figure(s) {', '.join(sorted(unknown))} not understood.")
    return base.with_(**given) if given else base


class RadioLine:
    """One direction of a link with a :class:`LinkProfile`.

    Args:
        link: the figures.
        rng: the random generator (seeded by the caller).

    Attributes:
        dropped: datagrams lost at random, in bursts or to a full queue.
        burst_dropped: of those, lost in a burst.
        overflowed: of those, dropped because the send queue was full.
        duplicated: datagrams delivered twice.
        reordered: datagrams held back so later ones overtook them.
    """

    def __init__(self, link: LinkProfile | None = None, rng: np.random.Generator | None = None) -> None:
        self.link = link if link is not None else LinkProfile()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._heap: list[tuple[float, int, bytes, Hashable]] = []
        self._order = itertools.count()
        self._busy_until_s = -math.inf  # the line is serialising until then
        self._last_fifo_s = -math.inf  # release time of the last in-order frame
        self._bad = False  # Gilbert–Elliott state
        self._state_s = -math.inf  # when the state was last drawn
        bl = self.link.burst_loss
        # Rates: leave a fade after burst_s on average; enter one so that the share of time in it is bl.
        self._rate_bg = 1.0 / self.link.burst_s
        self._rate_gb = self._rate_bg * bl / (1.0 - bl) if bl else 0.0
        self.dropped = 0
        self.burst_dropped = 0
        self.overflowed = 0
        self.duplicated = 0
        self.reordered = 0

    @property
    def transparent(self) -> bool:
        """No effect configured: datagrams pass straight through."""
        return self.link.transparent

    def _lost(self, t_s: float) -> bool:
        link, rng = self.link, self.rng
        if link.burst_loss:
            # Two-state Markov chain in continuous time: P(bad at t+dt) given the state at t.
            pi_bad = link.burst_loss
            dt = max(0.0, t_s - self._state_s)
            decay = math.exp(-(self._rate_gb + self._rate_bg) * dt) if math.isfinite(dt) else 0.0
            p_bad = pi_bad + (1.0 - pi_bad) * decay if self._bad else pi_bad * (1.0 - decay)
            self._bad = bool(rng.random() < p_bad)
            self._state_s = t_s
            if self._bad:
                self.burst_dropped += 1
                return True
        return bool(link.loss and rng.random() < link.loss)

    def push(self, data: bytes, addr: Hashable, now_s: float) -> None:
        """File a datagram sent (or received) at ``now_s``."""
        link, rng = self.link, self.rng
        t = now_s
        if link.bandwidth_bps:
            start = max(now_s, self._busy_until_s)
            if start - now_s > link.queue_s:  # the radio's buffer is full: tail drop
                self.dropped += 1
                self.overflowed += 1
                return
            t = start + link.serialisation_s(len(data))
            self._busy_until_s = t
        if self._lost(t):
            self.dropped += 1
            return
        copies = 1
        if link.duplicate and rng.random() < link.duplicate:
            copies = 2
            self.duplicated += 1
        for _ in range(copies):
            release = t + link.latency_s
            if link.jitter_s:
                release += float(rng.uniform(0.0, link.jitter_s))
            if link.reorder and rng.random() < link.reorder:
                release += float(rng.uniform(*REORDER_DELAY_S))
                self.reordered += 1
            else:
                release = max(release, self._last_fifo_s)  # a queue keeps its order
                self._last_fifo_s = release
            heapq.heappush(self._heap, (release, next(self._order), data, addr))

    def pop_ready(self, now_s: float) -> list[tuple[bytes, Hashable]]:
        """Datagrams whose release time has come, in release order."""
        out: list[tuple[bytes, Hashable]] = []
        heap = self._heap
        while heap and heap[0][0] <= now_s:
            _t, _n, data, addr = heapq.heappop(heap)
            out.append((data, addr))
        return out

    def next_release_s(self) -> float:
        """When the next held datagram is due (inf if none)."""
        return self._heap[0][0] if self._heap else math.inf

    def counters(self) -> dict[str, int]:
        """What the line did so far (for the snapshot and the log)."""
        return {"dropped": self.dropped, "burst_dropped": self.burst_dropped, "overflowed": self.overflowed,
                "duplicated": self.duplicated, "reordered": self.reordered}


def lines(link: LinkProfile, direction: str, rng: np.random.Generator) -> tuple[RadioLine, RadioLine]:
    """The (in, out) lines: ``direction`` "both", "in" (received) or "out" (sent) gets the profile."""
    none = LinkProfile()
    return (RadioLine(link if direction in ("both", "in") else none, rng),
            RadioLine(link if direction in ("both", "out") else none, rng))


__all__ = ["PRESETS", "LinkProfile", "RadioLine", "lines", "profile"]
