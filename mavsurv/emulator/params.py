"""The emulated vehicle's parameters: which it has (per autopilot, airframe and ``--params``), reads, late answers.

Pure: :class:`Params` maps parameter names onto the navigator's tunables (all
REAL32 on the wire) and records every PARAM_REQUEST_READ by name, so tests can
count what a ground station asked for.  A :class:`ParamProfile` says what kind
of vehicle the emulator claims to be and how its parameter service behaves:

* ``vehicle``: ``multicopter`` (HEARTBEAT type MAV_TYPE_QUADROTOR) or ``fixed_wing``
  (MAV_TYPE_FIXED_WING).  The airframe changes the HEARTBEAT and the parameter
  names (a fixed-wing PX4 has ``FW_AIRSPD_MAX`` and no ``MPC_*``; ArduPlane has
  ``AIRSPEED_MAX``/``WP_RADIUS`` and no ``WPNAV_*``), not the point-mass flight.
* ``params``: ``full`` (every parameter below), ``minimal`` (only the acceptance
  radius and the take-off and RTL altitudes: no speed limit, no fence), or
  ``none`` (no parameter at all: every read goes unanswered, as PX4 and ArduPilot
  do for a name they lack).
* ``delay_s``: answer each PARAM_REQUEST_READ this many real seconds late (a busy
  or slow parameter service).

Names and units follow the autopilots' parameter definitions (PX4
``mc_pos_control``/``fw_pos_control``/``navigator`` params, ArduPilot
``AC_WPNav.cpp``, ``ArduPlane/Parameters.cpp``; see
:mod:`mavsurv.mission.vehicle_params` for the ones the pre-flight checks read).
"""

from __future__ import annotations

import heapq
import math
from collections import Counter
from dataclasses import dataclass, replace
from typing import Any, Literal

from mavsurv.emulator.navigator import Navigator

VehicleKind = Literal["multicopter", "fixed_wing"]
ParamLevel = Literal["full", "minimal", "none"]
MAV_TYPE = {"multicopter": 2, "fixed_wing": 1}  # MAV_TYPE_QUADROTOR, MAV_TYPE_FIXED_WING


@dataclass(frozen=True, slots=True)
class ParamProfile:
    """The airframe the emulator claims and how its parameter service behaves (module docstring).

    Args:
        vehicle: "multicopter" or "fixed_wing".
        params: "full", "minimal" or "none".
        delay_s: real seconds before a PARAM_REQUEST_READ is answered (0 .. 10).
    """

    vehicle: VehicleKind = "multicopter"
    params: ParamLevel = "full"
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if self.vehicle not in MAV_TYPE:
            raise ValueError(f"vehicle={self.vehicle!r} not understood (multicopter, fixed_wing).")
        if self.params not in ("full", "minimal", "none"):
            raise ValueError(f"params={self.params!r} not understood (full, minimal, none).")
        if not (math.isfinite(self.delay_s) and 0.0 <= self.delay_s <= 10.0):
            raise ValueError(f"delay_s={self.delay_s} not understood (0 .. 10 s).")

    @property
    def mav_type(self) -> int:
        """HEARTBEAT.type for this airframe."""
        return MAV_TYPE[self.vehicle]


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One parameter: its name, the FlightParams field and the scale (wire = SI * scale)."""

    name: str
    target: str
    scale: float = 1.0


PX4_PARAMS = (
    ParamSpec("MPC_XY_CRUISE", "cruise_speed_m_s"),
    ParamSpec("NAV_ACC_RAD", "acceptance_radius_m"),
    ParamSpec("MIS_TAKEOFF_ALT", "takeoff_alt_m"),
    ParamSpec("RTL_RETURN_ALT", "rtl_alt_m"),
    ParamSpec("MPC_LAND_SPEED", "land_speed_m_s"),
    ParamSpec("MPC_XY_VEL_MAX", "limit:max_speed_m_s"),
    ParamSpec("MPC_ACC_HOR", "limit:accel_m_s2"),
    ParamSpec("MPC_Z_V_AUTO_UP", "limit:climb_m_s"),
    ParamSpec("MPC_Z_V_AUTO_DN", "limit:descend_m_s"),
    ParamSpec("GF_ACTION", "fence:GF_ACTION"),
)
ARDUPILOT_PARAMS = (
    ParamSpec("WPNAV_SPEED", "cruise_speed_m_s", 100.0),
    ParamSpec("WPNAV_RADIUS", "acceptance_radius_m", 100.0),
    ParamSpec("PILOT_TKOFF_ALT", "takeoff_alt_m", 100.0),
    ParamSpec("RTL_ALT", "rtl_alt_m", 100.0),
    ParamSpec("LAND_SPEED", "land_speed_m_s", 100.0),
    ParamSpec("WPNAV_ACCEL", "limit:accel_m_s2", 100.0),
    ParamSpec("WPNAV_SPEED_UP", "limit:climb_m_s", 100.0),
    ParamSpec("WPNAV_SPEED_DN", "limit:descend_m_s", 100.0),
    ParamSpec("FENCE_ENABLE", "fence:FENCE_ENABLE"),
    ParamSpec("FENCE_ACTION", "fence:FENCE_ACTION"),
)
#: A fixed-wing PX4 (``fw_pos_control``: airspeeds and TECS rates, m/s; no ``MPC_*``).
PX4_FW_PARAMS = (
    ParamSpec("FW_AIRSPD_TRIM", "cruise_speed_m_s"),
    ParamSpec("NAV_ACC_RAD", "acceptance_radius_m"),
    ParamSpec("MIS_TAKEOFF_ALT", "takeoff_alt_m"),
    ParamSpec("RTL_RETURN_ALT", "rtl_alt_m"),
    ParamSpec("FW_AIRSPD_MAX", "limit:max_speed_m_s"),
    ParamSpec("FW_T_CLMB_MAX", "limit:climb_m_s"),
    ParamSpec("FW_T_SINK_MAX", "limit:descend_m_s"),
    ParamSpec("GF_ACTION", "fence:GF_ACTION"),
)
#: ArduPlane 4.5 on (``ArduPlane/Parameters.cpp``: m/s and m; no ``WPNAV_*``).
ARDUPLANE_PARAMS = (
    ParamSpec("AIRSPEED_CRUISE", "cruise_speed_m_s"),
    ParamSpec("WP_RADIUS", "acceptance_radius_m"),
    ParamSpec("TKOFF_ALT", "takeoff_alt_m"),
    ParamSpec("RTL_ALTITUDE", "rtl_alt_m"),
    ParamSpec("AIRSPEED_MAX", "limit:max_speed_m_s"),
    ParamSpec("TECS_CLMB_MAX", "limit:climb_m_s"),
    ParamSpec("TECS_SINK_MAX", "limit:descend_m_s"),
    ParamSpec("FENCE_ENABLE", "fence:FENCE_ENABLE"),
    ParamSpec("FENCE_ACTION", "fence:FENCE_ACTION"),
)
_TABLES = {("px4", "multicopter"): PX4_PARAMS, ("ardupilot", "multicopter"): ARDUPILOT_PARAMS,
           ("px4", "fixed_wing"): PX4_FW_PARAMS, ("ardupilot", "fixed_wing"): ARDUPLANE_PARAMS}
_MINIMAL = frozenset({"acceptance_radius_m", "takeoff_alt_m", "rtl_alt_m"})


def param_specs(autopilot: str, profile: ParamProfile) -> tuple[ParamSpec, ...]:
    """The parameters a vehicle of this flavour and profile has."""
    table = _TABLES[(autopilot, profile.vehicle)]
    if profile.params == "none":
        return ()
    if profile.params == "minimal":
        return tuple(s for s in table if s.target in _MINIMAL)
    return table


class Params:
    """The PARAM_* interface over the navigator's tunables (all REAL32 on the wire).

    Attributes:
        profile: the airframe and parameter behaviour.
        reads: every name asked for by PARAM_REQUEST_READ, in order (unknown names too).
    """

    def __init__(self, nav: Navigator, profile: ParamProfile | None = None) -> None:
        self.nav = nav
        self.profile = profile or ParamProfile()
        self.specs = param_specs(nav.flavour, self.profile)
        self._index = {s.name: i for i, s in enumerate(self.specs)}
        self.reads: list[str] = []
        self._late: list[tuple[float, int, int, Any]] = []  # (due, order, index, peer)

    def __len__(self) -> int:
        return len(self.specs)

    def read_counts(self) -> Counter[str]:
        """How often each name was asked for (safe to call from another thread)."""
        return Counter(list(self.reads))

    def index_of(self, name: str) -> int | None:
        """Index of a parameter name, or None."""
        return self._index.get(name)

    def get(self, index: int) -> tuple[str, float]:
        """(name, wire value) of parameter ``index``."""
        spec = self.specs[index]
        return spec.name, self._read(spec.target) * spec.scale

    def answer_later(self, index: int, peer: Any, now_s: float) -> bool:
        """Queue the answer to a read when the profile delays them; False: answer now."""
        if self.profile.delay_s <= 0:
            return False
        heapq.heappush(self._late, (now_s + self.profile.delay_s, len(self.reads), index, peer))
        return True

    def due(self, now_s: float) -> list[tuple[int, Any]]:
        """(index, peer) of the delayed answers due at ``now_s``."""
        out: list[tuple[int, Any]] = []
        while self._late and self._late[0][0] <= now_s:
            _due, _n, index, peer = heapq.heappop(self._late)
            out.append((index, peer))
        return out

    def next_due_s(self) -> float:
        """When the next delayed answer is due (inf: none)."""
        return self._late[0][0] if self._late else math.inf

    def set(self, name: str, value: float) -> bool:
        """Set by name; False for an unknown name or a value that is not positive and finite."""
        i = self._index.get(name)
        if i is not None and self.specs[i].target.startswith("fence:"):  # small integers, 0 allowed
            return self.nav.geofence.set_param(self.specs[i].target[6:], value)
        if i is None or not (math.isfinite(value) and value > 0):
            return False
        spec = self.specs[i]
        si = value / spec.scale
        if spec.target.startswith("limit:"):
            self.nav.limits = replace(self.nav.limits, **{spec.target[6:]: si})
        else:
            setattr(self.nav.params, spec.target, si)
        return True

    def _read(self, target: str) -> float:
        if target.startswith("fence:"):
            return self.nav.geofence.params[target[6:]]
        if target.startswith("limit:"):
            return float(getattr(self.nav.limits, target[6:]))
        return float(getattr(self.nav.params, target))


__all__ = ["ARDUPILOT_PARAMS", "ARDUPLANE_PARAMS", "PX4_FW_PARAMS", "PX4_PARAMS", "ParamProfile", "ParamSpec",
           "Params", "param_specs"]
