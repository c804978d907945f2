"""What can bring an emulated vehicle down in flight: its battery, and a simulated failure.

Stepped with the navigator (simulated time).  The battery (:mod:`~mavsurv.emulator.battery`)
warns and takes its failsafe action; a failure set with :meth:`Health.fail` lands the vehicle
at a simulated time, as a drone lost to a fault would come down, and keeps it down: while it is
armed, whatever mode it is put in becomes LAND ("Simulated failure: landing" status text,
emergency severity).  The autopilots have no such mode; it is the fleet tests' model of losing
a drone (issue 19, ``fly --fail-drone K@T``).
"""

from __future__ import annotations

from mavsurv.emulator.battery import Battery, BatterySpec
from mavsurv.emulator.modes import Behaviour
from mavsurv.emulator.navigator import Navigator

_EMERGENCY = 0


class Health:
    """A vehicle's battery (or none) and its scheduled failure (or none)."""

    def __init__(self, battery: BatterySpec | None = None) -> None:
        self.battery = Battery(battery) if battery is not None else None
        self.fail_at_s: float | None = None
        self.failed = False

    @property
    def active(self) -> bool:
        """Whether stepping does anything."""
        return self.battery is not None or self.fail_at_s is not None or self.failed

    def fail(self, at_sim_s: float) -> None:
        """Fail (land and stay down) at simulated time ``at_sim_s`` (now if already past)."""
        self.fail_at_s = float(at_sim_s)

    def step(self, nav: Navigator, dt_s: float) -> None:
        """One physics step of ``dt_s`` done by ``nav``: drain, warn, act."""
        if self.battery is not None:
            for r in self.battery.step(dt_s, armed=nav.armed, landed=nav.landed, flavour=nav.flavour):
                nav.failsafe(r.text, r.severity, r.event, r.act)
        if self.fail_at_s is not None and nav.sim_time_s + 1e-9 >= self.fail_at_s:
            self.fail_at_s, self.failed = None, True
            nav.failsafe("Simulated failure: landing", _EMERGENCY, "failure", Behaviour.LAND)
        elif self.failed and nav.armed and nav.behaviour is not Behaviour.LAND:
            nav.failsafe("Simulated failure: landing", _EMERGENCY, "failure", Behaviour.LAND)


__all__ = ["Health"]
