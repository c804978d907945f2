"""Commands to a vehicle over the pump: COMMAND_LONG with retries, arming, starting the
mission the way each autopilot needs it, and the vehicle's home position.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from mavsurv.errors import CommandRejected, LinkTimeout
from mavsurv.link.pump import MessagePump
from mavsurv.link.records import LinkParams, StatusFn, command_label, mav_result_name
from mavsurv.mission.items import MavCmd
from mavsurv.wire.dialect import mavlink

_COPTER_GUIDED = 4
_PX4_AUTO, _PX4_AUTO_MISSION = 4, 4
_MSG_HOME_POSITION = 242
_CMD_GET_HOME_POSITION = 410  # MAV_CMD_GET_HOME_POSITION, deprecated for REQUEST_MESSAGE(242) but still answered
HOME_TIMEOUT_S = 2.0
"""How long :meth:`CommandLink.home_position` waits for the vehicle's HOME_POSITION."""


class CommandLink(MessagePump):
    """The command side of a connected vehicle (see :class:`~mavsurv.link.vehicle_link.VehicleLink`).

    Attributes:
        autopilot: "px4", "ardupilot" or "generic" (from HEARTBEAT.autopilot).
        params: protocol timeouts and retries.
    """

    def __init__(self, conn: Any, address: str, params: LinkParams) -> None:
        super().__init__(conn, address, params.heartbeat_period_s)
        self.params = params
        self.autopilot = "generic"
        self.autopilot_id = 0

    def home_position(self, *, timeout_s: float = HOME_TIMEOUT_S) -> tuple[float, float, float] | None:
        """The vehicle's home ``(lat_deg, lon_deg, alt_m AMSL)`` from a HOME_POSITION received now, else None.

        Asks with MAV_CMD_REQUEST_MESSAGE(242); if that is refused, or nothing came in
        half of ``timeout_s``, with the legacy MAV_CMD_GET_HOME_POSITION as well.  A
        streamed HOME_POSITION arriving meanwhile counts too.  An earlier one is not
        trusted: home moves when the vehicle arms.
        """
        before = self._latest.get("HOME_POSITION")
        began = time.monotonic()
        deadline = began + timeout_s
        legacy_at = began + timeout_s / 2
        self._send_command(MavCmd.REQUEST_MESSAGE, [float(_MSG_HOME_POSITION)])
        legacy_sent = False
        while True:
            hp = self._latest.get("HOME_POSITION")
            if hp is not None and hp is not before and (hp.latitude, hp.longitude) != (0, 0):
                return hp.latitude / 1e7, hp.longitude / 1e7, hp.altitude / 1000.0
            wait_until = deadline if legacy_sent else min(deadline, legacy_at)
            msg = self._recv(wait_until, frozenset({"HOME_POSITION", "COMMAND_ACK"}))
            if msg is None:
                if time.monotonic() >= deadline:
                    return None
            elif msg.get_type() == "HOME_POSITION" or (
                    msg.command == MavCmd.REQUEST_MESSAGE
                    and msg.result in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_IN_PROGRESS)):
                continue
            elif msg.command != MavCmd.REQUEST_MESSAGE:
                continue  # an ACK of something else (or of the legacy command)
            if not legacy_sent:
                legacy_sent = True
                self._send_command(_CMD_GET_HOME_POSITION, [])

    # -- commands ---------------------------------------------------------------
    def command(self, command: int, params: Sequence[float] = (), *, timeout_s: float | None = None) -> int:
        """Send COMMAND_LONG (re-sent with rising confirmation) and return the MAV_RESULT code.

        Raises:
            LinkTimeout: no COMMAND_ACK after the retries.
        """
        wait_s = self.params.timeout_s if timeout_s is None else timeout_s
        for attempt in range(self.params.retries + 1):
            self._send_command(command, params, confirmation=attempt)
            deadline = time.monotonic() + wait_s
            while (msg := self._recv(deadline, frozenset({"COMMAND_ACK"}))) is not None:
                if msg.command != int(command):
                    continue
                if msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
                    deadline = time.monotonic() + wait_s
                    continue
                return int(msg.result)
        raise LinkTimeout(command_label(command), self.address, detail="no COMMAND_ACK")

    def _send_command(self, command: int, params: Sequence[float], *, confirmation: int = 0) -> None:
        """One COMMAND_LONG (params beyond those given are 0)."""
        p7 = list(params) + [0.0] * (7 - len(params))
        self._conn.mav.command_long_send(
            **self._ids(), command=int(command), confirmation=min(confirmation, 255),
            param1=p7[0], param2=p7[1], param3=p7[2], param4=p7[3], param5=p7[4], param6=p7[5], param7=p7[6],
        )

    def _command_ok(self, command: int, params: Sequence[float], label: str) -> None:
        res = self.command(command, params)
        if res != mavlink.MAV_RESULT_ACCEPTED:
            raise CommandRejected(label, mav_result_name(res), self._last_status())

    def _last_status(self) -> str:
        return self.statustexts[-1] if self.statustexts else ""

    def arm(self, *, timeout_s: float = 60.0, status: StatusFn | None = None) -> None:
        """Arm, retrying while the vehicle refuses (pre-arm checks not passed yet) until ``timeout_s``.

        Each refusal reports the vehicle's latest STATUSTEXT through ``status``.

        Raises:
            CommandRejected: still refused at the deadline (with the vehicle's last reason).
        """
        deadline = time.monotonic() + timeout_s
        self.statustexts.clear()
        while True:
            res = self.command(MavCmd.COMPONENT_ARM_DISARM, [1.0])
            if res == mavlink.MAV_RESULT_ACCEPTED:
                return
            retry = res in (mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
                            mavlink.MAV_RESULT_FAILED) and time.monotonic() + 1.0 <= deadline
            # The vehicle's STATUSTEXT with the reason usually follows its COMMAND_ACK.
            self._recv(time.monotonic() + (1.0 if retry else 0.3), frozenset())
            reason = self._last_status()
            if not retry:
                raise CommandRejected("arm", mav_result_name(res), reason or f"gave up after {timeout_s:g} s")
            if status is not None:
                status(f"arming refused ({mav_result_name(res)}){': ' + reason if reason else ''}; retrying")

    def start(self, *, arm_timeout_s: float = 60.0, status: StatusFn | None = None) -> None:
        """Arm and start the uploaded mission the way the autopilot needs it.

        ArduCopter: GUIDED, arm, MISSION_START (which switches to AUTO).
        PX4: arm, MISSION_START; if that is refused, DO_SET_MODE AUTO/MISSION (4/4).
        """
        flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        if self.autopilot == "ardupilot":
            self._command_ok(MavCmd.DO_SET_MODE, [flag, float(_COPTER_GUIDED)], "set mode GUIDED")
            self.arm(timeout_s=arm_timeout_s, status=status)
            self._command_ok(MavCmd.MISSION_START, [0.0, 0.0], "MISSION_START")
            return
        self.arm(timeout_s=arm_timeout_s, status=status)
        res = self.command(MavCmd.MISSION_START, [0.0, 0.0])
        if res == mavlink.MAV_RESULT_ACCEPTED:
            return
        if self.autopilot == "px4":
            self._command_ok(MavCmd.DO_SET_MODE, [flag, float(_PX4_AUTO), float(_PX4_AUTO_MISSION)],
                             "set mode AUTO.MISSION")
            return
        raise CommandRejected("MISSION_START", mav_result_name(res), self._last_status())

    def set_message_interval(self, message_id: int, interval_s: float) -> int:
        """Ask for a message stream (MAV_CMD_SET_MESSAGE_INTERVAL); returns the MAV_RESULT code."""
        return self.command(MavCmd.SET_MESSAGE_INTERVAL, [float(message_id), interval_s * 1e6])
