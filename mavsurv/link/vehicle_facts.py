"""Fetch what the pre-flight checks need from a connected vehicle: home, a few parameters, armed, in the air.

* the vehicle's type and firmware: HEARTBEAT.type (MAV_TYPE) and autopilot, and AUTOPILOT_VERSION
  (asked with MAV_CMD_REQUEST_MESSAGE 148 together with EXTENDED_SYS_STATE) where the vehicle sends it;
* parameters: the ones :func:`~mavsurv.mission.vehicle_params.check_params` names for that vehicle,
  read together (:meth:`~mavsurv.link.commands.CommandLink.read_params`: all PARAM_REQUEST_READs at
  once, one re-send, a wait that follows the round trip measured on the first request); a parameter
  the vehicle does not answer for is "not on this vehicle" (``VehicleFacts.missing``);
* armed: the vehicle's latest HEARTBEAT (MAV_MODE_FLAG_SAFETY_ARMED);
* in the air: EXTENDED_SYS_STATE.landed_state (asked with MAV_CMD_REQUEST_MESSAGE 245),
  IN_AIR, TAKEOFF or LANDING; unknown when the vehicle sends none;
* home: HOME_POSITION asked for now (:meth:`~mavsurv.link.commands.CommandLink.home_position`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping
from typing import Any

from mavsurv.link.commands import CommandLink
from mavsurv.mission import vehicle_params as vp
from mavsurv.mission.items import MavCmd
from mavsurv.mission.preflight import VehicleFacts
from mavsurv.wire.dialect import mavlink

_MSG_EXTENDED_SYS_STATE = 245
_MSG_AUTOPILOT_VERSION = 148
_FLYING_STATES = frozenset({
    mavlink.MAV_LANDED_STATE_IN_AIR, mavlink.MAV_LANDED_STATE_TAKEOFF, mavlink.MAV_LANDED_STATE_LANDING,
})


def read_param(link: CommandLink, name: str) -> float | None:
    """One parameter's value by name (:meth:`~mavsurv.link.commands.CommandLink.get_param`, type-decoded), or None."""
    got = link.get_param(name)
    return None if got is None else float(got[0])


def _flying(msg: Any) -> bool:
    return int(msg.landed_state) in _FLYING_STATES


def in_air(link: CommandLink, *, timeout_s: float = 1.5) -> bool | None:
    """Whether EXTENDED_SYS_STATE says the vehicle is in the air; None if it sends none.

    AUTOPILOT_VERSION is asked for in the same breath (kept as ``link.latest``), and the
    round trip to the first answer feeds the link's round-trip estimate.
    """
    before = link.latest("EXTENDED_SYS_STATE")
    version_before = link.latest("AUTOPILOT_VERSION")
    sent = time.monotonic()
    link._send_command(MavCmd.REQUEST_MESSAGE, [float(_MSG_EXTENDED_SYS_STATE)])
    if version_before is None:
        link._send_command(MavCmd.REQUEST_MESSAGE, [float(_MSG_AUTOPILOT_VERSION)])
    deadline = sent + timeout_s
    state: Any = None
    sampled = False
    wanted = frozenset({"EXTENDED_SYS_STATE", "AUTOPILOT_VERSION", "COMMAND_ACK"})
    while (msg := link._recv(deadline, wanted)) is not None:
        if not sampled:
            link._rtt.sample(time.monotonic() - sent)
            sampled = True
        if msg.get_type() == "EXTENDED_SYS_STATE" and msg is not before:
            state = msg
            if version_before is not None or link.latest("AUTOPILOT_VERSION") is not None:
                break
            deadline = min(deadline, time.monotonic() + link.param_wait_s() / 4)  # the version is optional
        elif msg.get_type() == "AUTOPILOT_VERSION" and state is not None:
            break
    if state is None:
        state = link.latest("EXTENDED_SYS_STATE")
    return None if state is None else _flying(state)


def params_to_read(link: CommandLink) -> tuple[vp.CheckParam, ...]:
    """The quantities the checks need from this vehicle (its autopilot, MAV_TYPE and, if known, firmware)."""
    av = link.latest("AUTOPILOT_VERSION")
    version = vp.firmware_version(int(av.flight_sw_version)) if av is not None else None
    return vp.check_params(link.autopilot, link.vehicle_type, version)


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


def fetch_vehicle_facts(link: Any, *, params: Iterable[str] | None = None, timeout_s: float = 2.0,
                        known: Mapping[str, float] | None = None, missing: Iterable[str] = ()) -> VehicleFacts:
    """Home, parameters, armed and in-air state of the vehicle.

    Args:
        link: a :class:`~mavsurv.link.vehicle_link.VehicleLink`, or the MAVSDK backend's link
            (which reads no parameters: the speed limit then falls back to ``--max-speed-m-s``).
        params: names to read (default: :func:`params_to_read` for this vehicle).
        timeout_s: wait for EXTENDED_SYS_STATE and HOME_POSITION.
        known: parameters already read in this session (name -> value): none is read again.
        missing: the parameters found absent then (with ``known``).
    """
    if not isinstance(link, CommandLink):
        return _mavsdk_facts(link, timeout_s)
    flying = in_air(link, timeout_s=timeout_s)
    values: dict[str, float] = dict(known or {})
    absent = set(missing)
    if known is None:
        groups = [[n] for n in params] if params is not None else [
            [n.name for n in cp.names] for cp in params_to_read(link)]
        got = link.read_params(groups)
        values.update({n: v for n, (v, _t) in got.items()})
        absent |= {n for g in groups for n in g if n not in got}
    home = link.home_position(timeout_s=timeout_s)
    link.recv(["HEARTBEAT"], timeout_s=0.0)  # take a queued HEARTBEAT into account for `armed`
    return VehicleFacts(home=home, params=values, armed=link.armed, in_air=flying, autopilot=link.autopilot,
                        source=link.address, vehicle_type=link.vehicle_type, missing=frozenset(absent))
