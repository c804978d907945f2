"""Manoeuvres outside the mission list: hover in place, the climb after a takeoff command,
return to launch and land.  A base of :class:`~mavsurv.emulator.navigator.Navigator`,
which owns the state these read and write.
"""

from __future__ import annotations

from mavsurv.emulator.dynamics import Body
from mavsurv.emulator.execution import ALT_ACCEPT_M
from mavsurv.emulator.modes import Behaviour
from mavsurv.emulator.nav_state import FlightParams, Leg


class Manoeuvres:
    """Target positions (ENU metres) of the non-mission behaviours."""

    # State and hooks the navigator provides (declared here for the type checker).
    flavour: str
    body: Body
    params: FlightParams
    armed: bool
    leg: Leg
    _hold_at: tuple[float, float, float] | None
    _takeoff_to: float | None

    @property
    def landed(self) -> bool:
        """Provided by the navigator."""
        raise NotImplementedError

    @property
    def behaviour(self) -> Behaviour:
        """Provided by the navigator."""
        raise NotImplementedError

    def note(self, text: str, severity: int = 6, event: str = "note") -> None:
        """Provided by the navigator."""
        raise NotImplementedError

    def touchdown(self) -> None:
        """Provided by the navigator."""
        raise NotImplementedError

    def _enter_mode(self, mode: str) -> None:
        """Provided by the navigator."""
        raise NotImplementedError

    def _set_armed(self, armed: bool) -> None:
        """Provided by the navigator."""
        raise NotImplementedError

    def hold_target(self) -> tuple[float, float, float] | None:
        """Hover where the vehicle is (None on the ground: stay parked)."""
        if self.landed and self.body.vu_m_s <= 0:
            return None
        if self._hold_at is None:
            self._hold_at = (self.body.e_m, self.body.n_m, self.body.u_m)
        return self._hold_at

    def _takeoff_target(self) -> tuple[float, float, float] | None:
        """Climb after NAV_TAKEOFF (the command); then hold (PX4: LOITER, ArduCopter: GUIDED)."""
        alt = self._takeoff_to if self._takeoff_to is not None else self.params.takeoff_alt_m
        target = (self.body.e_m, self.body.n_m, alt)
        if self.body.u_m >= alt - 0.5:
            self._takeoff_to = None
            self.note("Takeoff complete", 6, "takeoff_done")
            if self.flavour == "px4":
                self._enter_mode("LOITER")
            self._hold_at = target
        return target

    def rtl_target(self) -> tuple[float, float, float] | None:
        """Climb to the RTL altitude, fly home, land."""
        leg = self.leg
        if self.landed and leg.phase in ("start", "descend"):
            if self.armed and self.behaviour is Behaviour.MISSION:
                self.touchdown()  # an RTL item reached on the ground: done
            elif self.armed and self.behaviour is Behaviour.RTL:
                self._set_armed(False)
            return None
        if leg.phase == "start":
            far = self.body.horizontal_distance_m(0.0, 0.0) > self.params.acceptance_radius_m
            leg.phase = "climb" if far else "descend"
            leg.target = (self.body.e_m, self.body.n_m, max(self.body.u_m, self.params.rtl_alt_m))
            self.note("Returning to launch", 6, "rtl")
        if leg.phase == "climb":
            assert leg.target is not None
            if self.body.u_m >= leg.target[2] - ALT_ACCEPT_M:
                leg.phase = "home"
                leg.target = (0.0, 0.0, leg.target[2])
        if leg.phase == "home":
            assert leg.target is not None
            if self.body.horizontal_distance_m(0.0, 0.0) <= 0.5:
                leg.phase = "descend"
        if leg.phase == "descend":
            return (
                (0.0, 0.0, -1.0)
                if self.body.horizontal_distance_m(0, 0) < 1.0
                else (self.body.e_m, self.body.n_m, -1.0)
            )
        return leg.target

    def _land_target(self) -> tuple[float, float, float] | None:
        if self.landed:
            if self.armed:
                self._set_armed(False)  # LAND on the ground: disarm, as both autopilots do
            return None
        self.leg.phase = "land"
        return (self.body.e_m, self.body.n_m, -1.0)
