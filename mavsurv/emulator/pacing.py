"""When the emulator's loop wakes and how fast its simulated clock runs: a base of
:class:`~mavsurv.emulator.vehicle.Emulator` (one vehicle) that a fleet's loop uses too
(:mod:`~mavsurv.emulator.fleet`).
"""

from __future__ import annotations

from typing import Any

from mavsurv.emulator.clock import SimClock, max_steps
from mavsurv.emulator.fault_modes import FaultModes
from mavsurv.emulator.navigator import Navigator
from mavsurv.emulator.params import Params
from mavsurv.emulator.protocol import MissionServer
from mavsurv.emulator.radio import RadioLine
from mavsurv.emulator.telemetry import Telemetry

#: Position messages per wake-up at full rate: the loop wakes often enough to keep bursts this small.
_POSITION_PER_WAKE = 16
#: Longest sleep flying (events go out this promptly) and :attr:`Emulator.idle` (then only telemetry
#: deadlines, held datagrams and arriving datagrams wake the loop); shortest sleep.
_ACTIVE_WAIT_S, _IDLE_WAIT_S, _MIN_WAIT_S = 0.01, 1.0, 0.001


class Pacing:
    """The clock and wake-up rules of one vehicle (state provided by the emulator)."""

    speedup: float
    dt_s: float
    clock: SimClock
    telemetry: Telemetry
    nav: Navigator
    params: Params
    server: MissionServer
    faults: FaultModes | None
    faults_in: RadioLine
    faults_out: RadioLine

    def log_event(self, event: str, **data: Any) -> None:
        """Provided by the emulator."""
        raise NotImplementedError

    def run_steps(self, n: int) -> None:
        """Provided by the emulator."""
        raise NotImplementedError

    @property
    def effective_speedup(self) -> float:
        """Simulated seconds per real second now: the requested speed-up or the telemetry ceiling's."""
        return self.clock.speedup

    @property
    def idle(self) -> bool:
        """Landed, disarmed, no upload under way and no fault modes: nothing happens between deadlines."""
        return not self.nav.armed and self.nav.landed and not self.server.uploading and self.faults is None

    def next_wake_s(self, now: float) -> float:
        """Real time the loop must wake: next real-time message, position sample or held datagram."""
        pos_hz = self.telemetry.position_real_hz()
        cap = max(_MIN_WAIT_S, min(_ACTIVE_WAIT_S, _POSITION_PER_WAKE / pos_hz)) if pos_hz > 0 else _ACTIVE_WAIT_S
        c = self.clock
        pos_s = self.telemetry.next_position_real_s(c.real_s, c.sim_s, self.dt_s, c.steps)
        return min(self.telemetry.next_due_s(), pos_s, self.faults_in.next_release_s(), self.params.next_due_s(),
                   self.faults_out.next_release_s(), now + (_IDLE_WAIT_S if self.idle else cap))

    def speedup_ceiling(self) -> float:
        """The speed-up the position streams allow now (a client may change their rates)."""
        return min(self.speedup, self.telemetry.max_speedup())

    def position_per_step(self) -> float:
        """Position messages per physics step at the present speed-up."""
        return self.telemetry.position_real_hz() / self.effective_speedup * self.dt_s

    def set_speedup(self, now: float, eff: float) -> None:
        """Rebase the clock to run at ``eff`` (a fleet's clock is rebased by the fleet, then this is told)."""
        if self.clock.rebase(now, eff) or self.telemetry.speedup != eff:
            self.telemetry.speedup = eff
            self.log_event("speedup", requested=self.speedup, effective=eff)

    def _advance_sim(self, now: float) -> None:
        self.set_speedup(now, self.speedup_ceiling())
        # Falling behind: the simulated clock slips rather than spiral or burst.
        n = self.clock.due_steps(now, max_steps(self.position_per_step()))
        self.run_steps(n)
        self.clock.steps += n



__all__ = ["Pacing"]
