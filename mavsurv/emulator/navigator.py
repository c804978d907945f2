"""Mission execution and flight modes on top of the point mass: the emulated autopilot's brain.

Pure and driven by :meth:`Navigator.step` with a fixed ``dt_s`` of simulated
time.  It keeps no socket and no wall clock; what a client should hear about
(an item reached, the current item changed, a mode change, a status text) is
queued in :attr:`Navigator.events` for the socket layer to drain.

Mission semantics (documented in docs/emulator.md):

* NAV_TAKEOFF climbs vertically to its altitude (the item's lat/lon is not
  flown to); on the ground without a takeoff item, PX4 climbs to
  ``takeoff_alt_m`` first, ArduPilot refuses ("Auto: Missing Takeoff Cmd").
* NAV_WAYPOINT: reached inside the acceptance radius (param2, else the
  parameter) and 1 m vertically; then holds param1 seconds.  Without a hold
  and with a next leg it is flown through at a corner speed that depends on
  the turn (:func:`~mavsurv.emulator.execution.corner_speed_m_s`).
* DO_JUMP: param1 target seq, param2 repeats (-1 = forever, both flavours);
  DO_CHANGE_SPEED: param2 m/s (-1 unchanged, -2 default).
* NAV_LAND lands at its position, NAV_RETURN_TO_LAUNCH flies home and lands;
  both disarm on touchdown.
* Every item produces MISSION_ITEM_REACHED, DO commands included.  At the end
  PX4 switches to LOITER, ArduPilot stays in AUTO hovering at the last point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from mavsurv.emulator.dynamics import Body, Geo, Limits, step
from mavsurv.emulator.execution import mission_target
from mavsurv.emulator.geofence import CRITICAL, Geofence
from mavsurv.emulator.manoeuvres import Manoeuvres
from mavsurv.emulator.mission_replace import current_after_replace
from mavsurv.emulator.modes import BOOT_MODE, MODE_FOR, Behaviour, behaviour_of
from mavsurv.emulator.nav_state import (
    ACCEPTED,
    ACTIVE,
    COMPLETE,
    DENIED,
    FAILED,
    IN_AIR,
    LANDING,
    MAX_REACHED_KEPT,
    NO_MISSION,
    NOT_STARTED,
    ON_GROUND,
    PAUSED,
    TAKING_OFF,
    CurrentChanged,
    Event,
    FlightParams,
    Leg,
    Reached,
    StateChanged,
)
from mavsurv.emulator.payload import Payload
from mavsurv.emulator.protocol import Note
from mavsurv.mission.items import MavCmd, MavFrame, MissionItem


@dataclass(slots=True)
class Navigator(Manoeuvres):
    """The emulated autopilot: modes, arming, mission execution, point-mass flight.

    Args:
        flavour: "px4" or "ardupilot" (mode names, home slot, takeoff rule).
        geo: home position and the ENU frame around it.
        limits: kinematic limits.
        params: tunables.
    """

    flavour: str
    geo: Geo
    limits: Limits = field(default_factory=Limits)
    params: FlightParams = field(default_factory=FlightParams)
    body: Body = field(default_factory=Body)
    armed: bool = False
    mode: str = ""
    sim_time_s: float = 0.0
    items: tuple[MissionItem, ...] = ()
    current_seq: int = 0
    reached: list[int] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    finished: bool = False
    speed_m_s: float | None = None
    jumps: dict[int, int] = field(default_factory=dict)
    leg: Leg = field(default_factory=Leg)
    payload: Payload = field(default_factory=Payload)
    geofence: Geofence = field(init=False)
    _hold_at: tuple[float, float, float] | None = None
    _takeoff_to: float | None = None
    _land_cache: tuple[tuple[Limits, float], Limits] | None = None

    def __post_init__(self) -> None:
        if self.flavour not in ("px4", "ardupilot"):
            raise ValueError(f"flavour={self.flavour!r} not understood.")
        if not self.mode:
            self.mode = BOOT_MODE[self.flavour]
        self.geofence = Geofence(self.flavour)
        self.current_seq = self.first_seq

    # ----------------------------------------------------------- queries
    @property
    def first_seq(self) -> int:
        """First flown item: 1 with ArduPilot's home slot, else 0."""
        return 1 if self.flavour == "ardupilot" else 0

    @property
    def landed(self) -> bool:
        """On the ground and not climbing."""
        return self.body.u_m <= 0.05 and self.body.vu_m_s <= 0.0

    @property
    def behaviour(self) -> Behaviour:
        """What the current mode does."""
        return behaviour_of(self.flavour, self.mode)

    @property
    def mission_total(self) -> int:
        """Item count as MISSION_CURRENT.total reports it (ArduPilot's home excluded)."""
        n = len(self.items)
        return max(0, n - 1) if self.flavour == "ardupilot" else n

    @property
    def mission_state(self) -> int:
        """MISSION_STATE for MISSION_CURRENT."""
        if self.mission_total == 0:
            return NO_MISSION
        if self.finished:
            return COMPLETE
        if self.behaviour is Behaviour.MISSION and self.armed:
            return ACTIVE
        return PAUSED if self.reached else NOT_STARTED

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE."""
        if self.landed:
            return ON_GROUND
        if self.body.vu_m_s > 0.2 and self.body.u_m < 2.0:
            return TAKING_OFF
        if self.body.vu_m_s < -0.2 and self.body.u_m < 2.0:
            return LANDING
        return IN_AIR

    def has_mission(self) -> bool:
        """Whether there is anything to fly."""
        return self.mission_total > 0

    # ---------------------------------------------------------- commands
    def note(self, text: str, severity: int = 6, event: str = "note") -> None:
        """Queue a STATUSTEXT."""
        self.events.append(Note(text, severity, event))

    def arm(self, arm: bool, *, force: bool = False) -> int:
        """COMPONENT_ARM_DISARM; returns a MAV_RESULT."""
        if arm == self.armed:
            return ACCEPTED
        if arm:
            if self.flavour == "ardupilot" and self.behaviour is Behaviour.MISSION and not self._takeoff_first_ok():
                self.note("Auto: Missing Takeoff Cmd", 4)
                return FAILED
            self._set_armed(True)
            return ACCEPTED
        if not self.landed and not force:
            self.note("Disarming denied: vehicle in the air", 4)
            return DENIED
        if not self.landed:
            self.body = Body(e_m=self.body.e_m, n_m=self.body.n_m)  # forced in the air: drops
        self._set_armed(False)
        return ACCEPTED

    def set_mode(self, mode: str) -> int:
        """Switch flight mode; returns a MAV_RESULT."""
        b = behaviour_of(self.flavour, mode)
        if b is Behaviour.MISSION and not self.has_mission():
            self.note("Mission rejected: no mission uploaded", 4)
            return DENIED
        if (
            b is Behaviour.MISSION
            and self.flavour == "ardupilot"
            and self.armed
            and self.landed
            and not self._takeoff_first_ok()
        ):
            self.note("Auto: Missing Takeoff Cmd", 4)
            return FAILED
        if b is Behaviour.TAKEOFF and not self.armed:
            return DENIED
        if b is Behaviour.MISSION and self.finished:
            self.restart()  # re-engaging a completed mission flies it again
        self._enter_mode(mode)
        return ACCEPTED

    def start_mission(self, first: float, last: float) -> int:
        """MAV_CMD_MISSION_START with p1 first item, p2 last item."""
        if not self.has_mission():
            self.note("Mission start rejected: no mission", 4)
            return DENIED
        if self.flavour == "ardupilot":
            # ArduCopter: p1/p2 must be 0 (or unset); switches to AUTO and starts.
            if any(math.isfinite(p) and p != 0 for p in (first, last)):
                return DENIED
            return self.set_mode("AUTO")
        seq = int(first) if math.isfinite(first) else -1
        if not -1 <= seq < len(self.items):
            return DENIED
        if seq >= 0:
            self.set_current(seq)
        elif self.finished:
            self.restart()
        self._enter_mode("MISSION")
        if not self.armed:
            self._set_armed(True)  # PX4 arms on MISSION_START
        return ACCEPTED

    def takeoff(self, alt_m: float) -> int:
        """MAV_CMD_NAV_TAKEOFF outside a mission (alt relative to home; NaN = default)."""
        if not self.armed:
            self.note("Takeoff denied: disarmed", 4)
            return DENIED
        if self.flavour == "ardupilot" and self.mode != "GUIDED":
            return FAILED
        alt = alt_m if math.isfinite(alt_m) and alt_m > 0 else self.params.takeoff_alt_m
        self._enter_mode(MODE_FOR[self.flavour][Behaviour.TAKEOFF])
        self._takeoff_to = alt
        return ACCEPTED

    def change_speed(self, speed_m_s: float) -> int:
        """DO_CHANGE_SPEED p2: m/s, -1 unchanged, -2 default."""
        if not math.isfinite(speed_m_s) or speed_m_s == -1:
            return ACCEPTED
        if speed_m_s == -2:
            self.speed_m_s = None
            return ACCEPTED
        if speed_m_s <= 0:
            return DENIED
        self.speed_m_s = min(speed_m_s, self.limits.max_speed_m_s)
        return ACCEPTED

    def set_mission(self, items: tuple[MissionItem, ...]) -> None:
        """A new mission: kept index in flight in a mission mode (:mod:`.mission_replace`), else from item 1."""
        flying, old = self.armed and not self.landed and self.behaviour is Behaviour.MISSION, self.current_seq
        self.items = items
        if flying and self.has_mission():
            self.restart()  # fresh DO_JUMP counters and reached list, then the kept index
            self.set_current(current_after_replace(self.flavour, items, old))
            return
        self.restart()
        if self.behaviour is Behaviour.MISSION and not self.has_mission():
            self._enter_mode(MODE_FOR[self.flavour][Behaviour.HOLD])  # mission cleared under us: hold

    def goto(self, lat_deg: float, lon_deg: float, alt_m: float) -> int:
        """DO_REPOSITION: hold at a point (NaN keeps that coordinate); PX4 LOITER, ArduCopter GUIDED."""
        if not self.armed or self.landed:
            return DENIED
        e, n = self.body.e_m, self.body.n_m
        if math.isfinite(lat_deg) and math.isfinite(lon_deg):
            e, n = self.geo.to_enu(lat_deg, lon_deg)
        u = alt_m if math.isfinite(alt_m) else self.body.u_m
        self._enter_mode("LOITER" if self.flavour == "px4" else "GUIDED")
        self._hold_at = (e, n, max(u, 1.0))
        return ACCEPTED

    def restart(self) -> None:
        """Back to the first item with fresh DO_JUMP counters."""
        self.jumps.clear()
        self.reached.clear()
        self.finished = False
        self.leg = Leg()
        self.current_seq = self.first_seq if len(self.items) > self.first_seq else 0
        self.events.append(CurrentChanged(self.current_seq))

    def set_current(self, seq: int, *, reset_jumps: bool = False) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT; False for an invalid seq."""
        if seq == 0 and self.flavour == "ardupilot" and len(self.items) > 1:
            seq = 1  # ArduPilot never flies the home slot
        if not 0 <= seq < len(self.items):
            self.note(f"Set current rejected: item {seq} does not exist", 4)
            return False
        if reset_jumps:
            self.jumps.clear()
        self.current_seq = seq
        self.finished = False
        self.leg = Leg()
        self.events.append(CurrentChanged(seq))
        return True

    # -------------------------------------------------------------- step
    def step(self, dt_s: float) -> None:
        """Advance the simulation by ``dt_s`` seconds of simulated time."""
        self.sim_time_s += dt_s
        target: tuple[float, float, float] | None
        if not self.armed:
            target = None
        else:
            b = self.behaviour
            if b is Behaviour.MISSION:
                target = mission_target(self)
            elif b is Behaviour.RTL:
                target = self.rtl_target()
            elif b is Behaviour.LAND:
                target = self._land_target()
            elif b is Behaviour.TAKEOFF or self._takeoff_to is not None:
                target = self._takeoff_target()
            else:
                target = self.hold_target()
        was_landed = self.landed
        speed = self.speed_m_s if self.speed_m_s is not None else self.params.cruise_speed_m_s
        limits = self.limits
        if self.leg.phase in ("descend", "land") or self.behaviour is Behaviour.LAND:
            limits = self._landing_limits()
        fly_through = self.armed and self.behaviour is Behaviour.MISSION and self.leg.pass_m_s > 0
        self.body = step(self.body, target, speed, dt_s, limits, pass_m_s=self.leg.pass_m_s if fly_through else 0.0,
                         pass_at_m=self.leg.pass_at_m if fly_through else 0.0)
        if text := self.geofence.check(self.body.e_m, self.body.n_m, self.armed and not self.landed):
            self.fence_breach(text)
        if self.landed != was_landed:
            self.events.append(StateChanged("landed", str(self.landed)))
            if self.landed and self.armed and self.leg.phase in ("descend", "land"):
                self.touchdown()

    def fence_breach(self, text: str) -> None:
        """The geofence was breached: say so (critical) and take its action (emulator/geofence.py)."""
        self.note(text, CRITICAL, "fence_breach")
        if (act := self.geofence.action) is not None:
            self._enter_mode(MODE_FOR[self.flavour][act])

    def failsafe(self, text: str, severity: int, event: str, act: Behaviour | None) -> None:
        """A failsafe fired (battery, a simulated failure): say so; in the air, switch to ``act``'s mode."""
        self.note(text, severity, event)
        if act is not None and self.armed and not self.landed:
            self._enter_mode(MODE_FOR[self.flavour][act])
        elif act is not None and self.armed:
            self._set_armed(False)  # on the ground: stop the motors

    # ------------------------------------------------------------ internals
    def _landing_limits(self) -> Limits:
        """The limits with the descent rate capped at the land speed (cached per setting)."""
        key = (self.limits, self.params.land_speed_m_s)
        if self._land_cache is None or self._land_cache[0] != key:
            descend = min(self.limits.descend_m_s, max(self.params.land_speed_m_s, 0.1))
            self._land_cache = (key, replace(self.limits, descend_m_s=descend))
        return self._land_cache[1]

    def _set_armed(self, armed: bool) -> None:
        self.armed = armed
        self.events.append(StateChanged("armed", str(armed)))
        self.note("Armed" if armed else "Disarmed", 6, "armed" if armed else "disarmed")
        if not armed:
            self.leg = Leg()

    def _enter_mode(self, mode: str) -> None:
        if mode != self.mode:
            self.mode = mode
            self.events.append(StateChanged("mode", mode))
            self.events.append(CurrentChanged(self.current_seq))
        else:
            return  # same mode again: keep going
        self._hold_at = None
        self._takeoff_to = None
        self.leg = Leg()

    def _takeoff_first_ok(self) -> bool:
        """ArduCopter: on the ground, the current item must be a takeoff."""
        if not self.landed:
            return True
        if not 0 <= self.current_seq < len(self.items):
            return False
        return self.items[self.current_seq].command == MavCmd.NAV_TAKEOFF

    def alt_of(self, it: MissionItem) -> float:
        """Item altitude relative to home (flat terrain at home altitude)."""
        if it.frame in (MavFrame.GLOBAL, MavFrame.GLOBAL_INT):
            return it.z - self.geo.alt_m
        return it.z

    def pos_of(self, it: MissionItem) -> tuple[float, float, float]:
        """An item's position in ENU metres (altitude relative to home)."""
        if it.x == 0 and it.y == 0:  # 0/0 means "here", as both autopilots read it
            e, n = self.body.e_m, self.body.n_m
        else:
            e, n = self.geo.to_enu(it.lat_deg, it.lon_deg)
        return e, n, self.alt_of(it)

    def touchdown(self) -> None:
        """Landed at the end of LAND/RTL: disarm, and finish the mission item if it was one."""
        in_mission = self.behaviour is Behaviour.MISSION
        self.note("Landed", 6, "landed")
        if in_mission and 0 <= self.current_seq < len(self.items):
            self.mark_reached(self.current_seq)
            self.finish()
        self._set_armed(False)

    def mark_reached(self, seq: int) -> None:
        """Record and announce MISSION_ITEM_REACHED for ``seq``."""
        if len(self.reached) >= MAX_REACHED_KEPT:
            del self.reached[: MAX_REACHED_KEPT // 2]  # an endless patrol: keep the recent history
        self.reached.append(seq)
        self.events.append(Reached(seq))

    def finish(self) -> None:
        """The mission is complete: announce it; PX4 switches to LOITER if still flying."""
        self.finished = True
        self.note("Mission finished", 6, "mission_finished")
        self.events.append(CurrentChanged(self.current_seq))
        if self.flavour == "px4" and not self.landed:
            self._enter_mode("LOITER")

    def advance(self, to: int | None = None) -> None:
        """Make the next item (or ``to``) current; past the last item the mission is finished."""
        nxt = self.current_seq + 1 if to is None else to
        self.leg = Leg()
        if nxt >= len(self.items):
            self.finish()
            return
        self.current_seq = nxt
        self.events.append(CurrentChanged(nxt))
