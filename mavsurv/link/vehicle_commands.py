"""What a ground station does to a vehicle besides missions: modes, RTL, pause/resume, jump to an item,
a status summary, parameters, and arming the geofence.

Every function takes a connected :class:`~mavsurv.link.commands.CommandLink` (a
:class:`~mavsurv.link.vehicle_link.VehicleLink`) and either returns what the
vehicle confirmed or raises: :class:`~mavsurv.errors.CommandRejected` when it
refuses, :class:`~mavsurv.errors.LinkTimeout` when it does not answer,
:class:`~mavsurv.errors.VerifyError` when a parameter reads back different (the
parameter exchange itself is :meth:`~mavsurv.link.commands.CommandLink.set_param`).

Mode numbers: PX4 main/sub modes from ``px4_custom_mode.h``, ArduCopter's from
``ardupilotmega.xml`` (facts file §1.8).  Pause is the autopilot's hold mode
(PX4 AUTO.LOITER, ArduCopter LOITER), resume its mission mode (PX4
AUTO.MISSION, ArduCopter AUTO), which both continue from the current item.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

from mavsurv.errors import CommandRejected, InputError, LinkTimeout
from mavsurv.link.commands import CommandLink
from mavsurv.link.records import mav_result_name
from mavsurv.mission.items import MavCmd
from mavsurv.wire.dialect import mavlink, mavutil

#: Mode name -> DO_SET_MODE params 2 and 3 (custom main mode, sub mode).
PX4_MODES = {"MISSION": (4, 4), "LOITER": (4, 3), "RTL": (4, 5), "LAND": (4, 6), "POSCTL": (3, 0)}
COPTER_MODES = {"AUTO": (3, 0), "GUIDED": (4, 0), "LOITER": (5, 0), "RTL": (6, 0), "LAND": (9, 0), "BRAKE": (17, 0)}
#: The hold and mission modes per autopilot (pause / resume).
HOLD_MODE = {"px4": "LOITER", "ardupilot": "LOITER"}
MISSION_MODE = {"px4": "MISSION", "ardupilot": "AUTO"}
#: GPS_RAW_INT.fix_type names (GPS_FIX_TYPE, common.xml).
GPS_FIX = {0: "no GPS", 1: "no fix", 2: "2D fix", 3: "3D fix", 4: "DGPS", 5: "RTK float", 6: "RTK fixed",
           7: "static", 8: "PPP"}
#: Fence parameters per autopilot for ``--fence-enable`` and the breach action.
FENCE_ACTION_VALUES = {"px4": {"rtl": 3, "hold": 2}, "ardupilot": {"rtl": 1, "hold": 4}}


def _modes(link: CommandLink) -> dict[str, tuple[int, int]]:
    if link.autopilot == "px4":
        return PX4_MODES
    if link.autopilot == "ardupilot":
        return COPTER_MODES
    raise CommandRejected("set mode", "UNSUPPORTED", f"modes of a {link.autopilot} autopilot are not known")


def set_mode(link: CommandLink, mode: str) -> None:
    """DO_SET_MODE to a named mode of the vehicle's autopilot (see :data:`PX4_MODES`, :data:`COPTER_MODES`)."""
    table = _modes(link)
    if mode not in table:
        raise InputError(f"mode {mode!r} not known for {link.autopilot} (one of {', '.join(table)})")
    main, sub = table[mode]
    flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    res = link.command(MavCmd.DO_SET_MODE, [flag, float(main), float(sub)])
    if res != mavlink.MAV_RESULT_ACCEPTED:
        raise CommandRejected(f"set mode {mode}", mav_result_name(res), _reason(link))


def _reason(link: CommandLink) -> str:
    return link.statustexts[-1] if link.statustexts else ""


def rtl(link: CommandLink) -> None:
    """MAV_CMD_NAV_RETURN_TO_LAUNCH (both autopilots switch to their RTL mode)."""
    link.statustexts.clear()
    res = link.command(MavCmd.NAV_RETURN_TO_LAUNCH)
    if res != mavlink.MAV_RESULT_ACCEPTED:
        raise CommandRejected("return to launch", mav_result_name(res), _reason(link))


def pause(link: CommandLink) -> None:
    """Hold where the vehicle is (its hold mode); the mission keeps its current item."""
    set_mode(link, HOLD_MODE.get(link.autopilot, "LOITER"))


def resume(link: CommandLink) -> None:
    """Back to mission mode: the mission continues at its current item."""
    set_mode(link, MISSION_MODE.get(link.autopilot, "MISSION"))


def goto_item(link: CommandLink, seq: int, *, timeout_s: float = 5.0) -> int:
    """Make mission item ``seq`` current (the vehicle's numbering) and return the seq it reports.

    MAV_CMD_DO_SET_MISSION_CURRENT first; if the vehicle does not take the command,
    the MISSION_SET_CURRENT message.  Confirmed by MISSION_CURRENT.

    Raises:
        CommandRejected: refused, or MISSION_CURRENT names another item.
    """
    if seq < 0:
        raise InputError(f"item {seq}: items are numbered from 0")
    res = link.command(MavCmd.DO_SET_MISSION_CURRENT, [float(seq)])
    if res == mavlink.MAV_RESULT_UNSUPPORTED:
        link._conn.mav.mission_set_current_send(link.target_system, link.target_component, seq)
    elif res != mavlink.MAV_RESULT_ACCEPTED:
        raise CommandRejected(f"go to item {seq}", mav_result_name(res), _reason(link))
    deadline = time.monotonic() + timeout_s
    last = None
    while (msg := link._recv(deadline, frozenset({"MISSION_CURRENT"}))) is not None:
        last = msg.seq
        if last == seq:
            return seq
    raise CommandRejected(f"go to item {seq}", "NOT CONFIRMED",
                          f"MISSION_CURRENT says item {last}" if last is not None else "no MISSION_CURRENT")


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleStatus:
    """A vehicle's state from its telemetry (None: not reported within the wait)."""

    autopilot: str
    mode: str
    armed: bool
    lat_deg: float | None
    lon_deg: float | None
    rel_alt_m: float | None
    current_seq: int | None
    mission_total: int | None
    battery_pct: int | None
    voltage_v: float | None
    gps_fix: str | None
    satellites: int | None

    def to_json(self) -> dict[str, Any]:
        """As a JSON-ready mapping."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def lines(self) -> list[str]:
        """Human-readable lines."""
        def opt(v: object, fmt: str = "{}") -> str:
            return "unknown" if v is None else fmt.format(v)

        total = "" if self.mission_total is None else f" of {self.mission_total}"
        return [
            f"mode {self.mode}, {'armed' if self.armed else 'disarmed'} ({self.autopilot})",
            f"position {opt(self.lat_deg, '{:.7f}')} {opt(self.lon_deg, '{:.7f}')}, "
            f"{opt(self.rel_alt_m, '{:.1f}')} m above home",
            f"current item {opt(self.current_seq)}{total}",
            f"battery {opt(self.battery_pct, '{} %')}, {opt(self.voltage_v, '{:.2f} V')}",
            f"GPS {opt(self.gps_fix)}, {opt(self.satellites)} satellites",
        ]


_STATUS_MESSAGES = {"GLOBAL_POSITION_INT": 33, "MISSION_CURRENT": 42, "SYS_STATUS": 1, "GPS_RAW_INT": 24}


def status(link: CommandLink, *, timeout_s: float = 3.0) -> VehicleStatus:
    """Collect HEARTBEAT, GLOBAL_POSITION_INT, MISSION_CURRENT, SYS_STATUS and GPS_RAW_INT.

    Messages not heard within a second are asked for once with MAV_CMD_REQUEST_MESSAGE
    (without waiting for its ACK); what is still missing after ``timeout_s`` is None.
    """
    got: dict[str, Any] = {}
    deadline = time.monotonic() + timeout_s
    asked = False
    want = frozenset(_STATUS_MESSAGES) | {"HEARTBEAT"}
    while len(got) < len(want):
        now = time.monotonic()
        if now >= deadline:
            break
        if not asked and now > deadline - timeout_s + 1.0:
            asked = True
            for name, msg_id in _STATUS_MESSAGES.items():
                if name not in got:
                    link._send_command(MavCmd.REQUEST_MESSAGE, [float(msg_id)])
        msg = link._recv(min(deadline, now + 0.2), want)
        if msg is not None:  # the pump passes only our vehicle's component
            got[msg.get_type()] = msg
    hb = got.get("HEARTBEAT") or link.latest("HEARTBEAT")
    if hb is None:
        raise LinkTimeout("status", link.address, detail="no HEARTBEAT")
    gp, mc, ss, gps = (got.get(k) for k in ("GLOBAL_POSITION_INT", "MISSION_CURRENT", "SYS_STATUS", "GPS_RAW_INT"))
    return VehicleStatus(
        autopilot=link.autopilot,
        mode=mavutil.mode_string_v10(hb),
        armed=bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
        lat_deg=None if gp is None else gp.lat / 1e7,
        lon_deg=None if gp is None else gp.lon / 1e7,
        rel_alt_m=None if gp is None else gp.relative_alt / 1000.0,
        current_seq=None if mc is None else int(mc.seq),
        mission_total=None if mc is None or getattr(mc, "total", 65535) == 65535 else int(mc.total),
        battery_pct=None if ss is None or ss.battery_remaining < 0 else int(ss.battery_remaining),
        voltage_v=None if ss is None or ss.voltage_battery == 65535 else ss.voltage_battery / 1000.0,
        gps_fix=None if gps is None else GPS_FIX.get(gps.fix_type, f"fix type {gps.fix_type}"),
        satellites=None if gps is None or gps.satellites_visible == 255 else int(gps.satellites_visible),
    )


def position(link: CommandLink, *, timeout_s: float = 3.0) -> tuple[float, float, float]:
    """The vehicle's position now: GLOBAL_POSITION_INT latitude, longitude (deg) and relative altitude (m).

    Asked for once with MAV_CMD_REQUEST_MESSAGE when none arrives within a second.

    Raises:
        LinkTimeout: no GLOBAL_POSITION_INT within ``timeout_s``.
    """
    start = time.monotonic()
    deadline = start + timeout_s
    asked = False
    while (now := time.monotonic()) < deadline:
        if not asked and now > start + 1.0:
            asked = True
            link._send_command(MavCmd.REQUEST_MESSAGE, [float(_STATUS_MESSAGES["GLOBAL_POSITION_INT"])])
        msg = link._recv(min(deadline, now + 0.2), frozenset({"GLOBAL_POSITION_INT"}))
        if msg is not None:
            return msg.lat / 1e7, msg.lon / 1e7, msg.relative_alt / 1000.0
    raise LinkTimeout("position", link.address, detail="no GLOBAL_POSITION_INT")


# -- parameters ------------------------------------------------------------------------
def get_param(link: CommandLink, name: str) -> float:
    """Read one parameter as the vehicle reports it (:meth:`CommandLink.require_param`, typed).

    Raises:
        LinkTimeout: the vehicle sent no PARAM_VALUE for it (it has no such parameter).
    """
    return link.require_param(name)[0]


def set_param(link: CommandLink, name: str, value: float) -> float:
    """Set one parameter and check the value the vehicle reports back (:meth:`CommandLink.set_param`)."""
    if not math.isfinite(value):
        raise InputError(f"parameter {name}: value {value} not understood")
    return link.set_param(name, value)


def enable_fence(link: CommandLink, action: str = "rtl") -> dict[str, float]:
    """Arm the uploaded geofence with its breach action; return the parameters set (each read back).

    ArduPilot: FENCE_ACTION (1 RTL or land, 4 brake or land) then FENCE_ENABLE = 1.
    PX4: GF_ACTION (3 return, 2 hold), which is also what makes PX4 act on a breach.
    """
    values = FENCE_ACTION_VALUES.get(link.autopilot)
    if values is None:
        raise InputError(f"--fence-enable: a {link.autopilot} autopilot's fence parameters are not known")
    if action not in values:
        raise InputError(f"fence action {action!r} not understood (rtl or hold)")
    if link.autopilot == "ardupilot":
        plan = {"FENCE_ACTION": float(values[action]), "FENCE_ENABLE": 1.0}
    else:
        plan = {"GF_ACTION": float(values[action])}
    return {name: set_param(link, name, v) for name, v in plan.items()}


def nearest_item_in_flight(link: CommandLink, mission: Any, facts: Any) -> Any:
    """``upload --start-at nearest``: the new mission's waypoint nearest to the flying vehicle.

    Raises MavsurvError (exit 1, before anything is uploaded) when the vehicle is not flying.
    """
    from mavsurv.errors import MavsurvError
    from mavsurv.mission.nearest import nearest_waypoint

    if not (facts.armed and facts.in_air):
        raise MavsurvError("--start-at nearest replaces a mission in flight; the vehicle is not flying "
                           "(nothing uploaded; upload without --start-at, or with --start)")
    lat, lon, _ = position(link)
    return nearest_waypoint(mission, lat, lon)
