"""Fetch what the pre-flight checks need from a connected vehicle: home, a few parameters, armed, in the air.

* home: HOME_POSITION asked for now (:meth:`~mavsurv.link.commands.CommandLink.home_position`);
* parameters: PARAM_REQUEST_READ by name, answered by PARAM_VALUE (MAVLink parameter
  protocol); a parameter the vehicle does not answer for is simply absent;
* armed: the vehicle's latest HEARTBEAT (MAV_MODE_FLAG_SAFETY_ARMED);
* in the air: EXTENDED_SYS_STATE.landed_state (asked with MAV_CMD_REQUEST_MESSAGE 245),
  IN_AIR, TAKEOFF or LANDING; unknown when the vehicle sends none.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from typing import Any

from mavsurv.link.commands import CommandLink
from mavsurv.mission.items import MavCmd
from mavsurv.mission.preflight import SPEED_PARAMS, VehicleFacts
from mavsurv.wire.dialect import mavlink

_MSG_EXTENDED_SYS_STATE = 245
_FLYING_STATES = frozenset({
    mavlink.MAV_LANDED_STATE_IN_AIR, mavlink.MAV_LANDED_STATE_TAKEOFF, mavlink.MAV_LANDED_STATE_LANDING,
})
#: Parameters read for the checks, per autopilot: the speed limit and the default acceptance radius.
FACT_PARAMS: dict[str, tuple[str, ...]] = {
    "ardupilot": (SPEED_PARAMS["ardupilot"][0], "WPNAV_RADIUS"),
    "px4": (SPEED_PARAMS["px4"][0], "NAV_ACC_RAD"),
}


def read_param(link: CommandLink, name: str) -> float | None:
    """One parameter's value by name (:meth:`~mavsurv.link.commands.CommandLink.get_param`, type-decoded), or None."""
    got = link.get_param(name)
    return None if got is None else float(got[0])


def in_air(link: CommandLink, *, timeout_s: float = 1.5) -> bool | None:
    """Whether EXTENDED_SYS_STATE says the vehicle is in the air; None if it sends none."""
    before = link.latest("EXTENDED_SYS_STATE")
    link._send_command(MavCmd.REQUEST_MESSAGE, [float(_MSG_EXTENDED_SYS_STATE)])
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = link.latest("EXTENDED_SYS_STATE")
        if got is not None and got is not before:
            return int(got.landed_state) in _FLYING_STATES
        link._recv(min(deadline, time.monotonic() + 0.1), frozenset({"EXTENDED_SYS_STATE"}))
    last = link.latest("EXTENDED_SYS_STATE")
    return None if last is None else int(last.landed_state) in _FLYING_STATES


def _mavsdk_facts(link: Any, timeout_s: float) -> VehicleFacts:
    """Facts through the MAVSDK backend's telemetry plugin (home, armed, in the air; no parameters)."""
    telemetry = link._telemetry
    home = None
    deadline = time.monotonic() + timeout_s
    while home is None and time.monotonic() < deadline:
        hp = telemetry.home()
        if all(math.isfinite(v) for v in (hp.latitude_deg, hp.longitude_deg, hp.absolute_altitude_m)):
            home = (float(hp.latitude_deg), float(hp.longitude_deg), float(hp.absolute_altitude_m))
        else:
            time.sleep(0.05)
    return VehicleFacts(home=home, params={}, armed=bool(telemetry.armed()), in_air=bool(telemetry.in_air()),
                        autopilot=link.autopilot, source=link.address)


def fetch_vehicle_facts(link: Any, *, params: Iterable[str] | None = None,
                        timeout_s: float = 2.0) -> VehicleFacts:
    """Home, parameters (default :data:`FACT_PARAMS` for the autopilot), armed and in-air state of the vehicle.

    ``link`` is a :class:`~mavsurv.link.vehicle_link.VehicleLink` or the MAVSDK backend's link (which
    reads no parameters: the speed limit then falls back to ``--max-speed-m-s``).
    """
    if not isinstance(link, CommandLink):
        return _mavsdk_facts(link, timeout_s)
    names = tuple(params) if params is not None else FACT_PARAMS.get(link.autopilot, ())
    values: dict[str, float] = {}
    for name in names:
        v = read_param(link, name)
        if v is not None:
            values[name] = v
    flying = in_air(link, timeout_s=timeout_s)
    home = link.home_position(timeout_s=timeout_s)
    link.recv(["HEARTBEAT"], timeout_s=0.0)  # take a queued HEARTBEAT into account for `armed`
    return VehicleFacts(home=home, params=values, armed=link.armed, in_air=flying,
                        autopilot=link.autopilot, source=link.address)
