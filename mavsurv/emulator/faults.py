"""Fault injection for a datagram stream: loss, duplication, reordering and delay.

The older, narrower face of :mod:`mavsurv.emulator.radio`: a :class:`FaultLine` is
a :class:`~mavsurv.emulator.radio.RadioLine` whose profile has only those four
figures.  Kept for the code and tests that build one by hand.
"""

from __future__ import annotations

import math

import numpy as np

from mavsurv.emulator.radio import REORDER_DELAY_S, LinkProfile, RadioLine


class FaultLine(RadioLine):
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
        super().__init__(LinkProfile(loss=min(loss, 0.999999), duplicate=min(duplicate, 0.999999),
                                     reorder=min(reorder, 0.999999), latency_s=delay_s), rng)
        self.loss = loss
        self.duplicate = duplicate
        self.reorder = reorder
        self.delay_s = delay_s


__all__ = ["REORDER_DELAY_S", "FaultLine"]
