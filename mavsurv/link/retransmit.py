"""When to re-send during a mission transfer: an adaptive retransmission timer with a fixed give-up time.

The devguide's fixed 250 ms per item (facts §1.3) is right for a 57,600 baud
radio and far too slow for a link with a round trip of a millisecond: at 20 %
loss each way a third of the round trips fail, and each failure costs the full
timer.  :class:`Retransmit` measures the round trip of every answered message
(Jacobson/Karels, RFC 6298: ``srtt``, ``rttvar``, ``rto = srtt + 4 rttvar``)
and re-sends after ``rto`` (doubled for each further re-send of the same
message, so a vehicle that never answers is not flooded), clamped to ``[MIN_RTO_S, wait_s]`` so it is never
slower than the devguide's timer.

We give up after ``(retries + 1) × max(wait_s, MIN_STALL_STEP_S)`` without
progress (any request from the vehicle counts): 3 s per item and 9 s for the
MISSION_COUNT and the final ACK by default — a little more patient than the
devguide's 6 × 250 ms per item, which a 20 % lossy link defeats about once per
15,000 items.
"""

from __future__ import annotations

import math

#: Shortest re-send timer: the emulator (and a busy autopilot) answer within a loop period.
MIN_RTO_S = 0.03
#: Shortest step used for the give-up time: a vehicle re-requests a lost item only every
#: 250 ms (PX4) to 1 s (ArduPilot), so 6 x 250 ms without any request can be mere bad luck
#: at 20 % loss (0.2^6 per item); 6 x 0.5 s = 3 s cannot, in practice (0.2^12).
MIN_STALL_STEP_S = 0.5


class Retransmit:
    """An RTT estimator and the re-send / give-up clock of one transfer.

    Args:
        retries: re-sends of the fixed-timer protocol the give-up time is derived from.
    """

    def __init__(self, retries: int) -> None:
        self.retries = retries
        self.srtt_s: float | None = None
        self.rttvar_s = 0.0
        self.resends = 0
        self._progress_s = -math.inf

    def sample(self, rtt_s: float) -> None:
        """A round trip measured on an answer to a message sent once (Karn: never to a re-sent one)."""
        if not (math.isfinite(rtt_s) and rtt_s >= 0):
            return
        if self.srtt_s is None:
            self.srtt_s, self.rttvar_s = rtt_s, rtt_s / 2
        else:
            self.rttvar_s = 0.75 * self.rttvar_s + 0.25 * abs(self.srtt_s - rtt_s)
            self.srtt_s = 0.875 * self.srtt_s + 0.125 * rtt_s

    def rto_s(self, wait_s: float, attempt: int = 0) -> float:
        """The re-send timer for a step whose devguide timer is ``wait_s``, doubled per re-send already made."""
        if self.srtt_s is None:
            return wait_s
        base = max(MIN_RTO_S, self.srtt_s + 4 * self.rttvar_s)
        return min(wait_s, base * 2.0 ** min(attempt, 16))

    def progress(self, now_s: float) -> None:
        """The transfer moved on: the give-up clock starts again."""
        self._progress_s = now_s

    def given_up(self, now_s: float, wait_s: float) -> bool:
        """Whether ``(retries + 1) × max(wait_s, MIN_STALL_STEP_S)`` passed without progress."""
        return now_s - self._progress_s >= (self.retries + 1) * max(wait_s, MIN_STALL_STEP_S)


__all__ = ["MIN_RTO_S", "Retransmit"]
