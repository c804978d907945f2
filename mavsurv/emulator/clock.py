"""The simulated clock of an emulator, or of a whole fleet of them (one shared object).

Simulated time runs at ``speedup`` simulated seconds per real second from a base
point (``real_s`` real, ``sim_s`` simulated); the physics has done ``steps``
fixed steps of ``dt_s``.  A rebase (a new speed-up) moves the base point, a
clock that falls behind slips (it drops the steps it cannot do rather than
spiral).  A fleet's vehicles all step to the same ``steps``, so they share one
simulated time (:class:`~mavsurv.emulator.fleet.EmulatedFleet`).
"""

from __future__ import annotations

from dataclasses import dataclass

_MAX_STEPS_PER_LOOP = 4000
#: Most position messages sent in one burst: more would overrun a client's UDP receive buffer.
_MAX_POSITION_BURST = 200


@dataclass(slots=True)
class SimClock:
    """Simulated time: ``sim_s + (now - real_s) * speedup`` is where the physics should be."""

    dt_s: float
    speedup: float
    real_s: float = 0.0
    sim_s: float = 0.0
    steps: int = 0

    @property
    def sim_time_s(self) -> float:
        """Simulated seconds done (whole steps; no float drift)."""
        return self.steps * self.dt_s

    def start(self, now_s: float) -> None:
        """Start (or restart) running from the steps done, at real time ``now_s``."""
        self.real_s, self.sim_s = now_s, self.steps * self.dt_s

    def rebase(self, now_s: float, speedup: float) -> bool:
        """Run at ``speedup`` from now on; whether it changed."""
        if speedup == self.speedup:
            return False
        self.sim_s += (now_s - self.real_s) * self.speedup
        self.real_s, self.speedup = now_s, speedup
        return True

    def due_steps(self, now_s: float, max_steps: int) -> int:
        """Steps the physics owes at real ``now_s``, at most ``max_steps`` (the clock slips beyond)."""
        target_s = self.sim_s + (now_s - self.real_s) * self.speedup
        n = int((target_s - self.steps * self.dt_s) / self.dt_s)
        if n > max_steps:
            self.sim_s -= (n - max_steps) * self.dt_s
            n = max_steps
        return max(n, 0)


def max_steps(position_per_step: float) -> int:
    """Most physics steps in one loop turn: a burst of position messages stays under its cap."""
    if position_per_step <= 0:
        return _MAX_STEPS_PER_LOOP
    return max(1, min(_MAX_STEPS_PER_LOOP, int(_MAX_POSITION_BURST / position_per_step)))


__all__ = ["SimClock", "max_steps"]
