"""Pre-flight checks of a mission against a vehicle, modelled on PX4's mission feasibility checks and QGC.

Pure: :func:`check_mission` takes a :class:`~mavsurv.mission.items.Mission`, the
:class:`VehicleFacts` a link fetched (or the mission's own planned home when
offline) and the :class:`Limits`, and returns one :class:`Finding` per check.
:func:`check_vehicle_state` refuses to change the mission of an armed or flying
vehicle.  Sources of each default (``docs/safety.md``):

* first waypoint within 900 m of home: PX4 ``MIS_DIST_1WP`` (default 900 m,
  ``src/modules/navigator/mission_feasibility_checker.cpp``
  ``checkDistanceToFirstWaypoint``);
* every leg within 900 m: PX4's former ``MIS_DIST_WPS`` (default 900 m, same file,
  ``checkDistancesBetweenWaypoints``);
* altitudes within [2, 120] m above home: 120 m is the common regulatory ceiling
  for small drones (EU 2019/947 open category, US 14 CFR 107.51 400 ft); 2 m keeps
  waypoints off the ground (PX4 refuses waypoints below home, ``checkHomePositionAltitude``);
* speed at most the vehicle's own limit (``MPC_XY_VEL_MAX`` on a PX4 multicopter,
  ``WPNAV_SPEED`` on ArduCopter, ... per vehicle type: :mod:`~mavsurv.mission.vehicle_params`),
  else 20 m/s; a parameter the vehicle was asked for and does not have is a
  "skipped" finding (``speed limit unknown: MPC_XY_VEL_MAX not on this vehicle``), not an error;
* a hold of at most 600 s and, if given, an estimated mission time within the
  battery budget (QGC shows the mission time in its plan view);
* no mission change on an armed or flying vehicle (QGC asks before it replaces
  the mission of a flying vehicle).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from mavsurv.mission import vehicle_params as vp
from mavsurv.mission.items import MavCmd, MavFrame, Mission, MissionItem
from mavsurv.survey.fleet_spec import CLIMB_M_S, DESCEND_M_S

Severity = Literal["ok", "error", "skipped"]
Action = Literal["upload", "clear", "start"]
_QUADROTOR = 2  # MAV_TYPE_QUADROTOR

#: Rough vertical rates for the mission-time estimate (one source with the fleet planner's sortie times).
_CLIMB_M_S = CLIMB_M_S
_DESCEND_M_S = DESCEND_M_S
#: Items walked for the mission-time estimate before a mission counts as endless.
_MAX_WALK = 200_000
_HOLD_COMMANDS = (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_DELAY, MavCmd.CONDITION_DELAY)
_RELATIVE_FRAMES = (MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT)
_AMSL_FRAMES = (MavFrame.GLOBAL, MavFrame.GLOBAL_INT)


@dataclass(frozen=True, slots=True, kw_only=True)
class Limits:
    """What a mission may ask for.  Each field is one CLI option (``--max-first-wp-m`` ...).

    Args:
        max_first_wp_m: horizontal distance from home to the first waypoint.
        max_leg_m: horizontal length of any leg between consecutive positions.
        min_alt_m: lowest altitude above home of a flown position (landing excluded).
        max_alt_m: highest altitude above home.
        max_speed_m_s: speed limit when the vehicle's own parameter is not known.
        max_hold_s: longest hold (waypoint param1, LOITER_TIME, DELAY).
        max_flight_s: battery budget for the estimated mission time; None = unchecked.
    """

    max_first_wp_m: float = 900.0
    max_leg_m: float = 900.0
    min_alt_m: float = 2.0
    max_alt_m: float = 120.0
    max_speed_m_s: float = 20.0
    max_hold_s: float = 600.0
    max_flight_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_first_wp_m", "max_leg_m", "max_speed_m_s", "max_hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v} not understood.")
        if not (math.isfinite(self.min_alt_m) and math.isfinite(self.max_alt_m) and self.min_alt_m < self.max_alt_m):
            raise ValueError(f"altitude range [{self.min_alt_m}, {self.max_alt_m}] not understood.")
        if self.max_flight_s is not None and not (math.isfinite(self.max_flight_s) and self.max_flight_s > 0):
            raise ValueError(f"max_flight_s={self.max_flight_s} not understood.")


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleFacts:
    """What the checks need to know about the vehicle.

    Args:
        home: (lat_deg, lon_deg, alt_m AMSL) of its current home; None = unknown.
        params: parameter name -> value as the vehicle reports it (wire units).
        armed: the vehicle's HEARTBEAT says armed.
        in_air: its EXTENDED_SYS_STATE says in the air (or taking off / landing); None = unknown.
        autopilot: "px4", "ardupilot" or "generic".
        source: where the facts come from, for the report ("planned home", "udpout:...").
        vehicle_type: its HEARTBEAT.type (MAV_TYPE; default a quadrotor), which decides the parameters used.
        missing: parameters asked for that the vehicle did not answer: "not on this vehicle".
    """

    home: tuple[float, float, float] | None = None
    params: Mapping[str, float] = field(default_factory=dict)
    armed: bool = False
    in_air: bool | None = None
    autopilot: str = "generic"
    source: str = "planned home"
    vehicle_type: int = _QUADROTOR
    missing: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        if self.home is not None and not all(math.isfinite(v) for v in self.home):
            raise ValueError(f"home={self.home} not understood.")

    @classmethod
    def offline(cls, mission: Mission) -> VehicleFacts:
        """Facts for a check without a vehicle: the mission's planned home, no parameters."""
        return cls(home=(mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_m),
                   autopilot=mission.autopilot, source="planned home")


@dataclass(frozen=True, slots=True, kw_only=True)
class Finding:
    """One line of the pre-flight report.

    Args:
        check: the item checked ("first waypoint", "altitude", ...).
        severity: "ok", "error", or "skipped" (what it needs is not on this vehicle).
        message: what was found, naming the limit and the option that sets it.
    """

    check: str
    severity: Severity
    message: str

    def line(self) -> str:
        """``check: message`` (a skipped one: ``check unknown: message``)."""
        return f"{self.check}{' unknown' if self.severity == 'skipped' else ''}: {self.message}"


def _one_per_check(bad: list[Finding], n_bad: int, what: str) -> list[Finding]:
    """The first failing item's finding, saying how many more items fail the same check."""
    if not bad:
        return []
    first = bad[0]
    more = f" (and {n_bad - 1} more {what})" if n_bad > 1 else ""
    return [Finding(check=first.check, severity="error", message=first.message + more)]


def errors(findings: list[Finding]) -> list[Finding]:
    """The failed checks."""
    return [f for f in findings if f.severity == "error"]


def skipped(findings: list[Finding]) -> list[Finding]:
    """The checks skipped because what they need is not on this vehicle."""
    return [f for f in findings if f.severity == "skipped"]


# -- geometry -----------------------------------------------------------------------------
def _distance_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Great-circle distance (haversine on the mean Earth radius; 0.5 % is plenty for a limit)."""
    lat1, lon1, lat2, lon2 = map(math.radians, (a[0], a[1], b[0], b[1]))
    h = math.sin((lat2 - lat1) / 2) ** 2 + math.cos(lat1) * math.cos(lat2) * math.sin((lon2 - lon1) / 2) ** 2
    return 2 * 6_371_008.8 * math.asin(min(1.0, math.sqrt(h)))


def _flown(mission: Mission) -> list[MissionItem]:
    first = 1 if mission.autopilot == "ardupilot" else 0  # ArduPilot's home slot is not flown
    return [it for it in mission.items[first:] if it.has_position and (it.x, it.y) != (0, 0)]


def _rel_alt_m(it: MissionItem, home_alt_m: float) -> float | None:
    if it.frame in _RELATIVE_FRAMES:
        return it.z
    if it.frame in _AMSL_FRAMES:
        return it.z - home_alt_m
    return None  # terrain frames: not relative to home


def _home(mission: Mission, facts: VehicleFacts) -> tuple[float, float, float]:
    return facts.home if facts.home is not None else (mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_m)


# -- the checks ---------------------------------------------------------------------------------
def check_mission(mission: Mission, facts: VehicleFacts, limits: Limits | None = None) -> list[Finding]:
    """Every mission check, in QGC's order of concern: position, altitude, speed, time.

    Returns:
        One finding per check (a failing one names the first item at fault and how many more fail).
    """
    lim = limits or Limits()
    home = _home(mission, facts)
    flown = _flown(mission)
    out: list[Finding] = []
    out += _first_waypoint(flown, home, lim)
    out += _legs(mission, flown, home, lim)
    out += _altitudes(flown, home, lim)
    out += _speed(mission, facts, lim)
    out += _acceptance(mission, facts)
    out += _holds(mission, lim)
    out += _flight_time(mission, home, lim)
    return out


def _first_waypoint(flown: list[MissionItem], home: tuple[float, float, float], lim: Limits) -> list[Finding]:
    name = "first waypoint"
    if not flown:
        return [Finding(check=name, severity="error", message="the mission has no position to fly to")]
    first = flown[0]  # as PX4: the first item with a position, a takeoff included
    d = _distance_m((home[0], home[1]), (first.lat_deg, first.lon_deg))
    if d > lim.max_first_wp_m:
        return [Finding(check=name, severity="error", message=(
            f"item {first.seq} is {d:,.0f} m from home, farther than {lim.max_first_wp_m:g} m "
            "(--max-first-wp-m; PX4 MIS_DIST_1WP)"))]
    return [Finding(check=name, severity="ok", message=f"{d:.0f} m from home (limit {lim.max_first_wp_m:g} m)")]


def _legs(mission: Mission, flown: list[MissionItem], home: tuple[float, float, float],
          lim: Limits) -> list[Finding]:
    name = "leg length"
    longest = 0.0
    bad: list[Finding] = []
    for a, b in zip(flown, flown[1:], strict=False):
        d = _distance_m((a.lat_deg, a.lon_deg), (b.lat_deg, b.lon_deg))
        longest = max(longest, d)
        if d > lim.max_leg_m:
            bad.append(Finding(check=name, severity="error", message=(
                f"items {a.seq} -> {b.seq} are {d:,.0f} m apart, more than {lim.max_leg_m:g} m (--max-leg-m)")))
    if any(it.command == MavCmd.NAV_RETURN_TO_LAUNCH for it in mission.items) and flown:
        last = flown[-1]
        d = _distance_m((last.lat_deg, last.lon_deg), (home[0], home[1]))
        longest = max(longest, d)
        if d > lim.max_leg_m:
            bad.append(Finding(check=name, severity="error", message=(
                f"the return from item {last.seq} to home is {d:,.0f} m, more than {lim.max_leg_m:g} m "
                "(--max-leg-m)")))
    return _one_per_check(bad, len(bad), "legs") or [
        Finding(check=name, severity="ok", message=f"longest {longest:.0f} m (limit {lim.max_leg_m:g} m)")]


def _altitudes(flown: list[MissionItem], home: tuple[float, float, float], lim: Limits) -> list[Finding]:
    name = "altitude"
    bad: list[Finding] = []
    alts: list[float] = []
    for it in flown:
        if it.command == MavCmd.NAV_LAND:
            continue  # a landing goes to the ground by design
        alt = _rel_alt_m(it, home[2])
        if alt is None:
            continue
        alts.append(alt)
        if not lim.min_alt_m <= alt <= lim.max_alt_m:
            side, limit, opt = (("below", lim.min_alt_m, "--min-alt-m") if alt < lim.min_alt_m
                                else ("above", lim.max_alt_m, "--max-alt-m"))
            bad.append(Finding(check=name, severity="error", message=(
                f"item {it.seq} at {alt:g} m relative to home is {side} {limit:g} m ({opt})")))
    if bad:
        return _one_per_check(bad, len(bad), "items")
    span = f"{min(alts):g}..{max(alts):g} m" if alts else "no altitude relative to home"
    return [Finding(check=name, severity="ok",
                    message=f"{span} relative to home (limits {lim.min_alt_m:g}..{lim.max_alt_m:g} m)")]


def _absent(cp: vp.CheckParam, facts: VehicleFacts) -> bool:
    """Whether the vehicle was asked for every name of ``cp`` and answered for none."""
    return all(n.name in facts.missing for n in cp.names)


def speed_limit(facts: VehicleFacts, lim: Limits) -> tuple[float, str]:
    """The speed limit (m/s) and where it comes from (the vehicle's parameter, else ``--max-speed-m-s``)."""
    cp = vp.find(facts.autopilot, facts.vehicle_type, vp.SPEED)
    got = vp.value_si(cp, facts.params) if cp is not None else None
    if got is not None and math.isfinite(got[0]) and got[0] > 0:
        return got[0], f"the vehicle's {got[1]}"
    return lim.max_speed_m_s, "--max-speed-m-s"


def _speed(mission: Mission, facts: VehicleFacts, lim: Limits) -> list[Finding]:
    name = "speed"
    limit, source = speed_limit(facts, lim)
    out: list[Finding] = []
    cp = vp.find(facts.autopilot, facts.vehicle_type, vp.SPEED)
    if cp is not None and source == "--max-speed-m-s" and _absent(cp, facts):
        out.append(Finding(check=vp.SPEED, severity="skipped", message=(
            f"{cp.label()} not on this vehicle; --max-speed-m-s ({lim.max_speed_m_s:g} m/s) applies")))
    speeds = [(it.seq, it.param2) for it in mission.items
              if it.command == MavCmd.DO_CHANGE_SPEED and math.isfinite(it.param2) and it.param2 > 0]
    bad = [Finding(check=name, severity="error", message=(
        f"item {seq} asks for {v:g} m/s, above {limit:g} m/s ({source})")) for seq, v in speeds if v > limit]
    bad = _one_per_check(bad, len(bad), "items")
    if not speeds and mission.cruise_speed_m_s > limit:
        bad.append(Finding(check=name, severity="error", message=(
            f"cruise speed {mission.cruise_speed_m_s:g} m/s is above {limit:g} m/s ({source})")))
    fastest = max([v for _, v in speeds] or [mission.cruise_speed_m_s])
    return out + (bad or [
        Finding(check=name, severity="ok", message=f"{fastest:g} m/s (limit {limit:g} m/s from {source})")])


def _acceptance(mission: Mission, facts: VehicleFacts) -> list[Finding]:
    """ArduCopter keeps no waypoint param2 (measured, facts §1.6a) and switches at its WPNAV_RADIUS: it must not be
    wider than the smallest radius the mission asks for (the builder caps radii to keep the no-fly margin).
    """
    name = vp.ACCEPTANCE
    cp = vp.find(facts.autopilot, facts.vehicle_type, name)
    got = vp.value_si(cp, facts.params) if cp is not None else None
    asked = [(it.seq, it.param2) for it in mission.items
             if it.command == MavCmd.NAV_WAYPOINT and math.isfinite(it.param2) and it.param2 > 0]
    if cp is None or not asked:
        return []
    if got is None or not math.isfinite(got[0]):
        absent = Finding(check=name, severity="skipped", message=f"{cp.label()} not on this vehicle; not checked")
        return [absent] if _absent(cp, facts) else []
    vehicle_m, pname = got
    seq, smallest = min(asked, key=lambda a: a[1])
    if vehicle_m > smallest + 1e-6:
        return [Finding(check=name, severity="error", message=(
            f"the vehicle's {pname} {vehicle_m:g} m is wider than the {smallest:g} m item {seq} asks for "
            f"(ArduCopter ignores param2: set {pname} to {smallest * 100:.0f} cm or less)"))]
    return [Finding(check=name, severity="ok",
                    message=f"the vehicle's {pname} {vehicle_m:g} m is within the mission's {smallest:g} m")]


def _hold_of(it: MissionItem) -> float | None:
    if it.command == MavCmd.NAV_LOITER_UNLIM:
        return math.inf
    if it.command in _HOLD_COMMANDS and math.isfinite(it.param1) and it.param1 > 0:
        return it.param1
    return None


def _holds(mission: Mission, lim: Limits) -> list[Finding]:
    name = "hold"
    holds = [(it.seq, h) for it in mission.items if (h := _hold_of(it)) is not None]
    bad = [Finding(check=name, severity="error", message=(
        f"item {seq} holds {'forever' if math.isinf(h) else f'{h:g} s'}, longer than {lim.max_hold_s:g} s "
        "(--max-hold-s)")) for seq, h in holds if h > lim.max_hold_s]
    bad = _one_per_check(bad, len(bad), "items")
    longest = max([h for _, h in holds] or [0.0])
    return bad or [Finding(check=name, severity="ok", message=f"longest {longest:g} s (limit {lim.max_hold_s:g} s)")]


def mission_time_s(mission: Mission, home: tuple[float, float, float] | None = None) -> float:
    """Estimated mission time: legs at the commanded speed, climbs and descents, holds, DO_JUMP repeats.

    An endless mission (a DO_JUMP repeating forever, LOITER_UNLIM) gives ``inf``.
    """
    hm = home or (mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_m)
    items = mission.items
    i = 1 if mission.autopilot == "ardupilot" else 0
    speed = mission.cruise_speed_m_s
    pos: tuple[float, float] = (hm[0], hm[1])
    alt = 0.0
    total = 0.0
    jumps: dict[int, int] = {}
    for _ in range(_MAX_WALK):
        if not 0 <= i < len(items):
            return total
        it = items[i]
        if it.command == MavCmd.DO_JUMP:
            repeats = int(it.param2) if math.isfinite(it.param2) else 0
            if repeats < 0:
                return math.inf
            if jumps.get(i, 0) < repeats and math.isfinite(it.param1):
                jumps[i] = jumps.get(i, 0) + 1
                i = int(it.param1)
                continue
        elif it.command == MavCmd.DO_CHANGE_SPEED and math.isfinite(it.param2) and it.param2 > 0:
            speed = it.param2
        elif it.command == MavCmd.NAV_RETURN_TO_LAUNCH:
            total += _distance_m(pos, (hm[0], hm[1])) / speed + alt / _DESCEND_M_S
            return total
        hold = _hold_of(it)
        if hold is not None:
            total += hold
        if it.has_position and it.command != MavCmd.NAV_LAND:
            if (it.x, it.y) != (0, 0) and it.command != MavCmd.NAV_TAKEOFF:
                nxt = (it.lat_deg, it.lon_deg)
                total += _distance_m(pos, nxt) / speed
                pos = nxt
            new_alt = _rel_alt_m(it, hm[2])
            if new_alt is not None:
                total += max(new_alt - alt, 0.0) / _CLIMB_M_S + max(alt - new_alt, 0.0) / _DESCEND_M_S
                alt = new_alt
        elif it.command == MavCmd.NAV_LAND:
            if (it.x, it.y) != (0, 0):
                total += _distance_m(pos, (it.lat_deg, it.lon_deg)) / speed
            total += alt / _DESCEND_M_S
            alt = 0.0
        if math.isinf(total):
            return total
        i += 1
    return math.inf


def _flight_time(mission: Mission, home: tuple[float, float, float], lim: Limits) -> list[Finding]:
    name = "mission time"
    t = mission_time_s(mission, home)
    shown = "endless" if math.isinf(t) else f"about {t:,.0f} s"
    if lim.max_flight_s is None:
        return [Finding(check=name, severity="ok", message=f"{shown} (no battery budget given: --max-flight-s)")]
    if t > lim.max_flight_s:
        return [Finding(check=name, severity="error", message=(
            f"{shown}, more than the battery budget {lim.max_flight_s:g} s (--max-flight-s)"))]
    return [Finding(check=name, severity="ok", message=f"{shown} (budget {lim.max_flight_s:g} s)")]


def check_vehicle_state(facts: VehicleFacts, action: Action, *, force: bool = False) -> list[Finding]:
    """Refuse to change the mission of an armed or flying vehicle unless ``force``."""
    name = "vehicle state"
    busy = [w for w, on in (("armed", facts.armed), ("in the air", bool(facts.in_air))) if on]
    if not busy:
        return [Finding(check=name, severity="ok", message="disarmed and on the ground")]
    state = " and ".join(busy)
    verb = {"upload": "uploading would replace its mission", "clear": "clearing would remove its mission",
            "start": "starting would change what it flies"}[action]
    if force:
        return [Finding(check=name, severity="ok", message=f"{state}; {verb} (--force given)")]
    return [Finding(check=name, severity="error", message=f"the vehicle is {state}: {verb} (--force overrides)")]
