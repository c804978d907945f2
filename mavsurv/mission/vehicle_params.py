"""Which vehicle parameters the pre-flight checks read, per autopilot and vehicle type (pure).

A check that needs a vehicle parameter names it here, per autopilot and per vehicle
kind (from HEARTBEAT.type, ``MAV_TYPE``): a fixed-wing PX4 has no ``MPC_*``, an
ArduPlane or Rover no ``WPNAV_*``, so they are not asked for them.  A quantity
renamed across firmware versions lists every name it had (newest first); the link
asks for all of them in one batch, or only for the one the vehicle's firmware
version (AUTOPILOT_VERSION.flight_sw_version) carries, where that is known.

Names and units of the speed limit, from the autopilots' source:

* PX4 multicopter: ``MPC_XY_VEL_MAX`` m/s
  (``src/modules/mc_pos_control/multicopter_position_control_limits_params.c``);
* PX4 fixed wing and VTOL: ``FW_AIRSPD_MAX`` m/s (``src/modules/fw_pos_control/fw_path_navigation_params.c``);
* PX4 rover: ``RO_SPEED_LIM`` m/s (``src/lib/rover_control/rovercontrol_params.yaml``, the v1.16 rovers;
  -1 = no limit), before that ``GND_SPEED_MAX`` m/s (``src/modules/rover_pos_control/rover_pos_control_params.c``);
* ArduCopter: ``WPNAV_SPEED`` cm/s (``libraries/AC_WPNav/AC_WPNav.cpp``, 4.7 and earlier), ``WP_SPD`` m/s
  in the same file on master (its "0 was SPEED": renamed, version not known here);
* ArduPlane and QuadPlane: ``AIRSPEED_MAX`` m/s (``ArduPlane/Parameters.cpp`` on master; from 4.5 on,
  inferred), ``ARSPD_FBW_MAX`` m/s in the same file up to 4.4;
* Rover: ``WP_SPEED`` m/s (``libraries/AR_WPNav/AR_WPNav.cpp``, Rover's ``WP_`` group).

The acceptance-radius check needs ``WPNAV_RADIUS`` (cm, ``AC_WPNav.cpp``) and only on
an ArduPilot multicopter: ArduCopter ignores a waypoint's param2 (facts §1.6a), while
ArduPlane keeps it (in one 16-bit field) and PX4 honours it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

Kind = Literal["multicopter", "fixed_wing", "vtol", "rover", "other"]

#: MAV_TYPE values (common.xml) per vehicle kind.
_MULTICOPTER = frozenset({2, 3, 4, 13, 14, 15, 29, 35, 43})  # QUADROTOR, COAXIAL, HELICOPTER, HEXA, OCTO, TRI,
#                                                             # DODECA, DECA, GENERIC_MULTIROTOR
_FIXED_WING = frozenset({1})
_VTOL = frozenset(range(19, 26))  # VTOL_TAILSITTER_DUOROTOR .. VTOL_RESERVED5
_ROVER = frozenset({10, 11})  # GROUND_ROVER, SURFACE_BOAT


def vehicle_kind(mav_type: int) -> Kind:
    """The vehicle kind of a HEARTBEAT.type (``MAV_TYPE``)."""
    if mav_type in _MULTICOPTER:
        return "multicopter"
    if mav_type in _FIXED_WING:
        return "fixed_wing"
    if mav_type in _VTOL:
        return "vtol"
    if mav_type in _ROVER:
        return "rover"
    return "other"


@dataclass(frozen=True, slots=True)
class ParamName:
    """One name a vehicle quantity has (had) and its wire units per SI unit.

    Args:
        name: the parameter name.
        per_si: wire value per SI unit (100 for cm/s and cm).
        since: first firmware version (major, minor) with this name; None = always.
        until: first firmware version without it; None = still there.
    """

    name: str
    per_si: float = 1.0
    since: tuple[int, int] | None = None
    until: tuple[int, int] | None = None

    def in_version(self, version: tuple[int, int] | None) -> bool:
        """Whether firmware ``version`` (None: unknown) may carry this name."""
        if version is None:
            return True
        return (self.since is None or version >= self.since) and (self.until is None or version < self.until)


@dataclass(frozen=True, slots=True)
class CheckParam:
    """The vehicle quantity a check needs: one of ``names`` answers for it.

    Args:
        check: the check that uses it ("speed limit", "acceptance radius").
        names: the names it is known by, newest first.
    """

    check: str
    names: tuple[ParamName, ...]

    def label(self) -> str:
        """``WPNAV_SPEED / WP_SPD``: the names, for a message."""
        return " / ".join(n.name for n in self.names)


SPEED = "speed limit"
ACCEPTANCE = "acceptance radius"
_PX4_MC_SPEED = CheckParam(SPEED, (ParamName("MPC_XY_VEL_MAX"),))
_PX4_FW_SPEED = CheckParam(SPEED, (ParamName("FW_AIRSPD_MAX"),))
_PX4_ROVER_SPEED = CheckParam(SPEED, (ParamName("RO_SPEED_LIM", since=(1, 16)), ParamName("GND_SPEED_MAX")))
_COPTER_SPEED = CheckParam(SPEED, (ParamName("WPNAV_SPEED", 100.0), ParamName("WP_SPD")))
_COPTER_RADIUS = CheckParam(ACCEPTANCE, (ParamName("WPNAV_RADIUS", 100.0),))
_PLANE_SPEED = CheckParam(SPEED, (ParamName("AIRSPEED_MAX", since=(4, 5)), ParamName("ARSPD_FBW_MAX", until=(4, 5))))
_ROVER_SPEED = CheckParam(SPEED, (ParamName("WP_SPEED"),))

#: What the checks read, per (autopilot, kind).  Not listed: nothing is read.
CHECK_PARAMS: dict[tuple[str, Kind], tuple[CheckParam, ...]] = {
    ("px4", "multicopter"): (_PX4_MC_SPEED,),
    ("px4", "fixed_wing"): (_PX4_FW_SPEED,),
    ("px4", "vtol"): (_PX4_FW_SPEED,),  # a mission's legs are flown as a fixed wing
    ("px4", "rover"): (_PX4_ROVER_SPEED,),
    ("ardupilot", "multicopter"): (_COPTER_SPEED, _COPTER_RADIUS),
    ("ardupilot", "fixed_wing"): (_PLANE_SPEED,),
    ("ardupilot", "vtol"): (_PLANE_SPEED,),  # QuadPlane: ArduPlane's parameters
    ("ardupilot", "rover"): (_ROVER_SPEED,),
}


def firmware_version(flight_sw_version: int) -> tuple[int, int] | None:
    """(major, minor) of AUTOPILOT_VERSION.flight_sw_version (PX4 and ArduPilot: major << 24 | minor << 16)."""
    major, minor = (flight_sw_version >> 24) & 0xFF, (flight_sw_version >> 16) & 0xFF
    return (major, minor) if flight_sw_version and (major or minor) else None


def check_params(autopilot: str, mav_type: int, version: tuple[int, int] | None = None) -> tuple[CheckParam, ...]:
    """The quantities to read from this vehicle, each with the names its firmware may use."""
    out: list[CheckParam] = []
    for cp in CHECK_PARAMS.get((autopilot, vehicle_kind(mav_type)), ()):
        names = tuple(n for n in cp.names if n.in_version(version)) or cp.names
        out.append(CheckParam(cp.check, names))
    return tuple(out)


def find(autopilot: str, mav_type: int, check: str) -> CheckParam | None:
    """The quantity ``check`` needs on this vehicle (all its names), or None if it needs none."""
    return next((cp for cp in CHECK_PARAMS.get((autopilot, vehicle_kind(mav_type)), ()) if cp.check == check), None)


def value_si(cp: CheckParam, params: Mapping[str, float]) -> tuple[float, str] | None:
    """The first of ``cp``'s names found in ``params`` (name -> wire value): (SI value, name), else None."""
    for n in cp.names:
        v = params.get(n.name)
        if v is not None:
            return float(v) / n.per_si, n.name
    return None
