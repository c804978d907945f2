"""Flight modes of the two flavours: names, HEARTBEAT custom_mode encoding, and what each mode does.

PX4 packs ``custom_mode`` as ``(main << 16) | (sub << 24)`` (``px4_custom_mode.h``);
ArduCopter uses a plain number (``ardupilotmega.xml`` COPTER_MODE).  Names are
the ones pymavlink's ``mavutil.mode_string_v10`` prints, so a client and the
emulator agree on what a mode is called.
"""

from __future__ import annotations

from enum import Enum


class Behaviour(Enum):
    """What the vehicle does in a mode."""

    HOLD = "hold"  # hover where it is (on the ground: stay there)
    MISSION = "mission"
    RTL = "rtl"
    LAND = "land"
    TAKEOFF = "takeoff"


#: PX4: name -> (main mode, sub mode, behaviour).
PX4_MODES: dict[str, tuple[int, int, Behaviour]] = {
    "MANUAL": (1, 0, Behaviour.HOLD),
    "ALTCTL": (2, 0, Behaviour.HOLD),
    "POSCTL": (3, 0, Behaviour.HOLD),
    "TAKEOFF": (4, 2, Behaviour.TAKEOFF),
    "LOITER": (4, 3, Behaviour.HOLD),
    "MISSION": (4, 4, Behaviour.MISSION),
    "RTL": (4, 5, Behaviour.RTL),
    "LAND": (4, 6, Behaviour.LAND),
    "ACRO": (5, 0, Behaviour.HOLD),
    "OFFBOARD": (6, 0, Behaviour.HOLD),
    "STABILIZED": (7, 0, Behaviour.HOLD),
}

#: ArduCopter: name -> (custom mode number, behaviour).
COPTER_MODES: dict[str, tuple[int, Behaviour]] = {
    "STABILIZE": (0, Behaviour.HOLD),
    "ACRO": (1, Behaviour.HOLD),
    "ALT_HOLD": (2, Behaviour.HOLD),
    "AUTO": (3, Behaviour.MISSION),
    "GUIDED": (4, Behaviour.HOLD),
    "LOITER": (5, Behaviour.HOLD),
    "RTL": (6, Behaviour.RTL),
    "LAND": (9, Behaviour.LAND),
    "POSHOLD": (16, Behaviour.HOLD),
    "BRAKE": (17, Behaviour.HOLD),
    "SMART_RTL": (21, Behaviour.RTL),
}

#: The mode each flavour boots in.
BOOT_MODE = {"px4": "LOITER", "ardupilot": "STABILIZE"}
#: Name of the mission / hold / RTL / land / takeoff mode per flavour.
MODE_FOR = {
    "px4": {
        Behaviour.MISSION: "MISSION",
        Behaviour.HOLD: "LOITER",
        Behaviour.RTL: "RTL",
        Behaviour.LAND: "LAND",
        Behaviour.TAKEOFF: "TAKEOFF",
    },
    "ardupilot": {
        Behaviour.MISSION: "AUTO",
        Behaviour.HOLD: "LOITER",
        Behaviour.RTL: "RTL",
        Behaviour.LAND: "LAND",
        Behaviour.TAKEOFF: "GUIDED",
    },
}


def behaviour_of(flavour: str, mode: str) -> Behaviour:
    """The behaviour of a mode name."""
    if flavour == "px4":
        return PX4_MODES[mode][2]
    return COPTER_MODES[mode][1]


def custom_mode_of(flavour: str, mode: str) -> int:
    """HEARTBEAT.custom_mode for a mode name."""
    if flavour == "px4":
        main, sub, _ = PX4_MODES[mode]
        return (main << 16) | (sub << 24)
    return COPTER_MODES[mode][0]


def mode_from_custom(flavour: str, custom_mode: int, custom_sub_mode: int | None = None) -> str | None:
    """The mode name for a custom mode, or None if there is no such mode.

    For PX4, ``custom_sub_mode`` given means DO_SET_MODE's separate main/sub
    (p2/p3); without it ``custom_mode`` is the packed 32-bit value of SET_MODE.
    """
    if flavour == "px4":
        if custom_sub_mode is None:
            main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        else:
            main, sub = custom_mode, custom_sub_mode
        for name, (m, s, _b) in PX4_MODES.items():
            if m == main and (s == sub or (m != 4 and sub == 0)):
                return name
        if main == 4 and sub == 1:  # AUTO.READY: treat as hold
            return "LOITER"
        return None
    for name, (num, _b) in COPTER_MODES.items():
        if num == custom_mode:
            return name
    return None
