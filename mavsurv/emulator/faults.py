"""Fault injection for a datagram stream: loss, duplication, reordering and delay.

Pure apart from the clock passed in: :meth:`FaultLine.push` files a datagram
with its release time, :meth:`FaultLine.pop_ready` hands back those due.
A seeded ``numpy.random.Generator`` makes a run's fault pattern reproducible
for the same sequence of pushes.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Hashable

import numpy as np

#: Extra delay given to a frame picked for reordering, so later frames overtake it.
REORDER_DELAY_S = (0.005, 0.03)


class FaultLine:
    """A lossy, duplicating, reordering, delaying pipe.

    Args:
        loss: probability that a datagram is dropped.
        duplicate: probability that a datagram is delivered twice.
        reorder: probability that a datagram is held back so later ones overtake it.
        delay_s: fixed latency added to every datagram.
        rng: the random generator (seeded by the caller).
    """

    def __init__(
        self,
        *,
        loss: float = 0.0,
        duplicate: float = 0.0,
        reorder: float = 0.0,
        delay_s: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        for name, p in (("loss", loss), ("duplicate", duplicate), ("reorder", reorder)):
            if not (math.isfinite(p) and 0.0 <= p <= 1.0):
                raise ValueError(f"{name}={p} not understood (a probability in [0, 1]).")
        if not (math.isfinite(delay_s) and delay_s >= 0.0):
            raise ValueError(f"delay_s={delay_s} not understood.")
        self.loss = loss
        self.duplicate = duplicate
        self.reorder = reorder
        self.delay_s = delay_s
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._heap: list[tuple[float, int, bytes, Hashable]] = []
        self._order = itertools.count()
        self.dropped = 0
        self.duplicated = 0
        self.reordered = 0

    @property
    def transparent(self) -> bool:
        """No faults configured: datagrams pass straight through."""
        return not (self.loss or self.duplicate or self.reorder or self.delay_s)

    def push(self, data: bytes, addr: Hashable, now_s: float) -> None:
        """File a datagram sent/received at ``now_s``."""
        if self.loss and self.rng.random() < self.loss:
            self.dropped += 1
            return
        copies = 1
        if self.duplicate and self.rng.random() < self.duplicate:
            copies = 2
            self.duplicated += 1
        for _ in range(copies):
            t = now_s + self.delay_s
            if self.reorder and self.rng.random() < self.reorder:
                t += float(self.rng.uniform(*REORDER_DELAY_S))
                self.reordered += 1
            heapq.heappush(self._heap, (t, next(self._order), data, addr))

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
