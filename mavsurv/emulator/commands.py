"""COMMAND_LONG / COMMAND_INT handling and SET_MODE (the parameters: :mod:`~mavsurv.emulator.params`).

Pure: :class:`CommandHandler` turns a command id and its seven params into a
MAV_RESULT by calling the :class:`~mavsurv.emulator.navigator.Navigator`, and
says which messages the socket layer must send or re-schedule
(REQUEST_MESSAGE, SET_MESSAGE_INTERVAL).  NaN params mean "not set".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mavsurv.emulator.modes import mode_from_custom
from mavsurv.emulator.nav_state import ACCEPTED, DENIED, FAILED, UNSUPPORTED
from mavsurv.emulator.navigator import Navigator

# MAV_CMD ids handled here (common.xml).
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_DO_SET_MODE = 176
CMD_DO_REPOSITION = 192
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_MISSION_CURRENT = 224
CMD_MISSION_START = 300
CMD_COMPONENT_ARM_DISARM = 400
CMD_GET_HOME_POSITION = 410
CMD_SET_MESSAGE_INTERVAL = 511
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_PROTOCOL_VERSION = 519
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
ARM_FORCE_MAGIC = 21196

#: Messages the emulator can send on request (ids from common.xml).
MSG_HEARTBEAT = 0
MSG_SYS_STATUS = 1
MSG_GPS_RAW_INT = 24
MSG_ATTITUDE = 30
MSG_GLOBAL_POSITION_INT = 33
MSG_MISSION_CURRENT = 42
MSG_BATTERY_STATUS = 147
MSG_AUTOPILOT_VERSION = 148
MSG_EXTENDED_SYS_STATE = 245
MSG_HOME_POSITION = 242
SENDABLE = frozenset(
    {
        MSG_HEARTBEAT,
        MSG_SYS_STATUS,
        MSG_GPS_RAW_INT,
        MSG_ATTITUDE,
        MSG_GLOBAL_POSITION_INT,
        MSG_MISSION_CURRENT,
        MSG_AUTOPILOT_VERSION,
        MSG_HOME_POSITION,
        MSG_EXTENDED_SYS_STATE,
        MSG_BATTERY_STATUS,
    }
)


@dataclass(frozen=True, slots=True)
class Outcome:
    """What a command did: the COMMAND_ACK result, plus work for the socket layer.

    Args:
        result: MAV_RESULT for COMMAND_ACK.
        send: message ids to send once now.
        interval: (message id, interval in µs; -1 off, 0 default) to re-schedule.
        set_current: a new current mission seq was set (send MISSION_CURRENT).
    """

    result: int
    send: tuple[int, ...] = ()
    interval: tuple[int, float] | None = None
    set_current: bool = False


def _set(p: float) -> bool:
    return math.isfinite(p)


# -------------------------------------------------------------------- commands
@dataclass(slots=True)
class CommandHandler:
    """Dispatch MAV_CMDs to the navigator.

    Args:
        nav: the navigator the commands act on.
    """

    nav: Navigator

    def handle(self, command: int, p: tuple[float, float, float, float, float, float, float]) -> Outcome:
        """Execute one command; unknown commands are UNSUPPORTED."""
        nav = self.nav
        if command == CMD_COMPONENT_ARM_DISARM:
            if not _set(p[0]) or p[0] not in (0.0, 1.0):
                return Outcome(DENIED)
            return Outcome(nav.arm(p[0] == 1.0, force=_set(p[1]) and int(p[1]) == ARM_FORCE_MAGIC))
        if command == CMD_DO_SET_MODE:
            return Outcome(self.set_mode_params(p[0], p[1], p[2]))
        if command == CMD_MISSION_START:
            return Outcome(nav.start_mission(p[0], p[1]))
        if command == CMD_NAV_TAKEOFF:
            return Outcome(nav.takeoff(p[6]))
        if command == CMD_NAV_RETURN_TO_LAUNCH:
            return Outcome(nav.set_mode("RTL") if nav.armed else DENIED)
        if command == CMD_NAV_LAND:
            return Outcome(nav.set_mode("LAND") if nav.armed else DENIED)
        if command == CMD_DO_REPOSITION:
            return Outcome(nav.goto(p[4], p[5], p[6]))
        if command == CMD_DO_CHANGE_SPEED:
            return Outcome(nav.change_speed(p[1]) if _set(p[1]) else ACCEPTED)
        if command == CMD_DO_SET_MISSION_CURRENT:
            seq = int(p[0]) if _set(p[0]) else -1
            reset = _set(p[1]) and p[1] == 1.0
            if seq == -1:
                if reset:
                    nav.set_current(nav.current_seq, reset_jumps=True)
                return Outcome(ACCEPTED, set_current=True)
            ok = nav.set_current(seq, reset_jumps=reset)
            return Outcome(ACCEPTED if ok else DENIED, set_current=ok)
        if command == CMD_REQUEST_MESSAGE:
            msg_id = int(p[0]) if _set(p[0]) else -1
            if msg_id not in SENDABLE:
                return Outcome(UNSUPPORTED)
            return Outcome(ACCEPTED, send=(msg_id,))
        if command == CMD_SET_MESSAGE_INTERVAL:
            msg_id = int(p[0]) if _set(p[0]) else -1
            if msg_id not in SENDABLE:
                return Outcome(UNSUPPORTED)
            return Outcome(ACCEPTED, interval=(msg_id, p[1] if _set(p[1]) else 0.0))
        if command == CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return Outcome(ACCEPTED, send=(MSG_AUTOPILOT_VERSION,))
        if command == CMD_GET_HOME_POSITION:
            return Outcome(ACCEPTED, send=(MSG_HOME_POSITION,))
        return Outcome(UNSUPPORTED)

    def set_mode_params(self, base_mode: float, custom: float, sub: float) -> int:
        """DO_SET_MODE: p1 base mode (needs CUSTOM_MODE_ENABLED), p2 custom, p3 PX4 sub mode."""
        if not (_set(base_mode) and int(base_mode) & 1 and _set(custom)):
            return DENIED
        if self.nav.flavour == "px4":
            name = mode_from_custom("px4", int(custom), int(sub) if _set(sub) else 0)
        else:
            name = mode_from_custom("ardupilot", int(custom))
        if name is None:
            return FAILED
        return self.nav.set_mode(name)

    def set_mode_message(self, base_mode: int, custom_mode: int) -> int:
        """The SET_MODE message: PX4 packs main/sub in the 32-bit custom_mode."""
        if not base_mode & 1:
            return DENIED
        name = mode_from_custom(self.nav.flavour, custom_mode)
        if name is None:
            return FAILED
        return self.nav.set_mode(name)
