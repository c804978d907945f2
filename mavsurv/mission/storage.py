"""What an autopilot keeps of an uploaded mission item, and what it gives back on download.

Pure tables (no pymavlink), shared by the emulator (which stores items through
them, so downloads return what a real vehicle returns) and by the read-back
verifier (which compares only what the target keeps, with its rounding).

ArduPilot packs each item into a 15-byte record (``AP_Mission::mavlink_int_to_mission_cmd``
on upload, ``mission_cmd_to_mavlink_int`` on download, ``libraries/AP_Mission/AP_Mission.cpp``;
measured on ArduCopter 4.7-dev SITL, facts file §1.6a):

* each command keeps only some params, several as small integers (a C float -> integer
  conversion, which truncates toward zero; out-of-range values saturate as ARM's VCVT does);
* every other param reads back as 0; ``autocontinue`` reads back as 1;
* a position is kept as degE7 and the altitude in whole centimetres
  (``alt = z * 100`` into an int32, read back as ``alt / 100``), and the frame comes back
  without ``_INT`` (6 -> 3, 5 -> 0, 11 -> 10);
* NaN is refused in every param except param4 of NAV_WAYPOINT/LAND/TAKEOFF
  (``AP_Mission::sanity_check_params``), and an unknown command is UNSUPPORTED;
* the home item at seq 0 is replaced by the vehicle's home (done by the mission server).

PX4 keeps items as MISSION_ITEM_INT and gives back what was sent for every command
the project emits (facts file §1.6b: a 17-item mission with take-off, waypoints
with hold and acceptance radius, DO_CHANGE_SPEED and land read back identical; no
home item in the list).  Its table is therefore the identity, at the wire's float32.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from typing import Literal

from mavsurv.mission.items import (
    GLOBAL_FRAMES,
    PLAIN_FRAME,
    MavFrame,
    MavMissionResult,
    MissionItem,
    MissionType,
)

#: How one param is stored: ``f32`` kept as a float; ``u8``/``u16``/``i16`` a C integer
#: conversion; ``sign`` -1 if negative else +1 (NaN gives +1); ``pos`` 1 if > 0 else 0;
#: ``zero`` not stored (reads back 0).
Keep = Literal["f32", "u8", "u16", "i16", "sign", "pos", "zero"]

_RANGES: dict[str, tuple[int, int]] = {"u8": (0, 255), "u16": (0, 65535), "i16": (-32768, 32767)}


@dataclass(frozen=True, slots=True)
class Rule:
    """What one autopilot keeps of one command.

    Args:
        params: how param1..param4 are stored (see :data:`Keep`).
        location: x/y/z are a stored position (degE7 and, on ArduPilot, centimetres).
        extra: for a command without location, which of x/y/z are kept and how
            (e.g. ArduPilot's DO_DIGICAM_CONTROL keeps x (shoot) and y (command id) as small integers).
        source: where the rule comes from.
    """

    params: tuple[Keep, Keep, Keep, Keep]
    location: bool = False
    extra: tuple[tuple[str, Keep], ...] = ()
    source: str = ""


_AP = "AP_Mission.cpp mavlink_int_to_mission_cmd/mission_cmd_to_mavlink_int; facts §1.6a"
_AP_SRC = "AP_Mission.cpp mavlink_int_to_mission_cmd/mission_cmd_to_mavlink_int (not measured)"
_Z: Keep = "zero"

#: ArduCopter (facts §1.6a table, ``AP_Mission.cpp``).  Keyed by MAV_CMD id.
ARDUPILOT_RULES: dict[int, Rule] = {
    16: Rule(("u16", _Z, _Z, _Z), location=True, source=_AP + ": Copter keeps the hold time only"),
    17: Rule((_Z, _Z, "sign", _Z), location=True, source=_AP_SRC),
    18: Rule(("u8", _Z, "u8", "pos"), location=True, source=_AP_SRC),
    19: Rule(("u16", _Z, "sign", "pos"), location=True, source=_AP),
    20: Rule((_Z, _Z, _Z, _Z), source=_AP),
    21: Rule(("u16", _Z, _Z, "sign"), location=True, source=_AP),
    22: Rule(("u16", _Z, _Z, _Z), location=True, source=_AP),
    82: Rule(("u16", _Z, _Z, _Z), location=True, source=_AP_SRC),
    93: Rule(("f32", "f32", "f32", "f32"), source=_AP_SRC),
    112: Rule(("f32", _Z, _Z, _Z), source=_AP_SRC),
    115: Rule(("i16", "u8", "i16", "u8"), source=_AP_SRC),
    177: Rule(("u16", "i16", _Z, _Z), source=_AP),
    178: Rule(("u8", "f32", "f32", _Z), source=_AP),
    179: Rule(("u16", _Z, _Z, _Z), location=True, source=_AP_SRC),
    183: Rule(("u8", "u16", _Z, _Z), source=_AP_SRC),
    189: Rule((_Z, _Z, _Z, _Z), location=True, source=_AP_SRC),
    195: Rule(("f32", _Z, _Z, _Z), location=True, source=_AP),
    197: Rule(("f32", _Z, _Z, _Z), source=_AP),
    201: Rule(("u16", _Z, _Z, _Z), location=True, source=_AP_SRC),
    203: Rule(("f32", "f32", "f32", "f32"), extra=(("x", "u8"), ("y", "u8")), source=_AP),
    205: Rule(("f32", "f32", "f32", _Z), source=_AP),
    206: Rule(("f32", _Z, _Z, _Z), source=_AP_SRC),
    207: Rule(("u16", _Z, _Z, _Z), source=_AP),
    1000: Rule(("f32", "f32", "f32", "f32"), extra=(("x", "u16"), ("z", "f32")), source=_AP),
    2000: Rule(("f32", "f32", "f32", "f32"), source=_AP),
    # VIDEO_START/STOP_CAPTURE keep p1, the video stream id, as a uint8 (AP_Mission.cpp
    # video_start_capture / video_stop_capture: video_stream_id = packet.param1; not measured).
    2500: Rule(("u8", _Z, _Z, _Z), source=_AP_SRC),
    2501: Rule(("u8", _Z, _Z, _Z), source=_AP_SRC),
}

#: ArduPlane's waypoint: acceptance radius and pass-by distance in one 16-bit field (facts §1.6a).
ARDUPLANE_WAYPOINT = Rule((_Z, "u8", "u8", _Z), location=True, source=_AP + ": Plane keeps radius and pass-by")

#: ArduPilot accepts NaN only in these params (``AP_Mission::sanity_check_params``): command -> 0-based indices.
ARDUPILOT_NAN_OK: dict[int, frozenset[int]] = {16: frozenset({3}), 21: frozenset({3}), 22: frozenset({3}),
                                               84: frozenset({3}), 85: frozenset({2, 3})}

_PX4 = "facts §1.6b: PX4 v1.15.4 SITL read back identical (MISSION_ITEM_INT, mission_block)"
_ALL: tuple[Keep, Keep, Keep, Keep] = ("f32", "f32", "f32", "f32")
_XYZ: tuple[tuple[str, Keep], ...] = (("x", "f32"), ("y", "f32"), ("z", "f32"))
#: PX4: every command the project emits comes back as sent (facts §1.6b).
PX4_RULES: dict[int, Rule] = {
    cmd: Rule(_ALL, location=cmd in (16, 19, 21, 22, 195, 201), extra=_XYZ, source=_PX4)
    for cmd in (16, 19, 20, 21, 22, 177, 178, 195, 197, 201, 203, 205, 207, 1000, 2000, 2001, 2500, 2501)
}
#: PX4 for any other command: kept as sent too (PX4 stores params 1-7 of DO commands as given, inferred).
PX4_DEFAULT = Rule(_ALL, extra=_XYZ, source=_PX4 + " (inferred for commands not measured)")
#: ArduPilot for a command without a rule: assume only a position survives (facts §1.6a, last paragraph).
ARDUPILOT_DEFAULT = Rule((_Z, _Z, _Z, _Z), location=True, source="facts §1.6a: no item-specific rule")


def f32(v: float) -> float:
    """The value as a float32 field carries it (NaN stays NaN; beyond float32 becomes inf)."""
    if not math.isfinite(v):
        return v
    try:
        return float(struct.unpack("<f", struct.pack("<f", v))[0])
    except OverflowError:
        return math.copysign(math.inf, v)


def c_int(v: float, kind: str) -> int:
    """A C float -> integer conversion into ``kind`` (u8/u16/i16/i32): truncate, saturate, NaN -> 0."""
    lo, hi = _RANGES.get(kind, (-(2**31), 2**31 - 1))
    if math.isnan(v):
        return 0
    if math.isinf(v):
        return hi if v > 0 else lo
    return max(lo, min(hi, int(v)))


def _stored_param(v: float, keep: Keep) -> float:
    w = f32(v)
    if keep == "f32":
        return w
    if keep == "zero":
        return 0.0
    if keep == "sign":
        return -1.0 if w < 0 else 1.0  # NaN < 0 is False: +1
    if keep == "pos":
        return 1.0 if w > 0 else 0.0
    return float(c_int(w, keep))


def rule_for(command: int, autopilot: str, *, plane: bool = False) -> Rule:
    """The storage rule of ``command`` on ``autopilot`` ("ardupilot"; anything else is PX4's)."""
    if autopilot == "ardupilot":
        if plane and command == 16:
            return ARDUPLANE_WAYPOINT
        return ARDUPILOT_RULES.get(command, ARDUPILOT_DEFAULT)
    return PX4_RULES.get(command, PX4_DEFAULT)


def alt_cm(z: float) -> int:
    """ArduPilot's stored altitude: ``int32(z * 100.0f)`` in float32 arithmetic, centimetres."""
    return c_int(f32(f32(z) * 100.0), "i32")


def stored_item(item: MissionItem, autopilot: str, *, plane: bool = False) -> MissionItem:
    """What ``autopilot`` gives back on download for ``item`` uploaded as it is.

    Fence and rally items (mission_type 1, 2) are returned as sent, at float32.
    """
    if item.mission_type != MissionType.MISSION or autopilot != "ardupilot":
        return replace(item, param1=f32(item.param1), param2=f32(item.param2), param3=f32(item.param3),
                       param4=f32(item.param4), z=f32(item.z))
    rule = rule_for(item.command, autopilot, plane=plane)
    p = [_stored_param(v, k) for v, k in zip((item.param1, item.param2, item.param3, item.param4),
                                             rule.params, strict=True)]
    if rule.location:
        frame = int(PLAIN_FRAME.get(item.frame, item.frame))  # type: ignore[call-overload]
        if frame not in GLOBAL_FRAMES:
            frame = MavFrame.GLOBAL  # stored as an absolute location
        x, y, z = item.x, item.y, f32(alt_cm(item.z) / 100.0)
    else:
        frame = MavFrame.MISSION
        kept = dict(rule.extra)
        x = int(_stored_param(float(item.x), kept["x"])) if "x" in kept else 0
        y = int(_stored_param(float(item.y), kept["y"])) if "y" in kept else 0
        z = _stored_param(item.z, kept["z"]) if "z" in kept else 0.0
    return replace(item, frame=frame, current=0, autocontinue=1, param1=p[0], param2=p[1], param3=p[2],
                   param4=p[3], x=x, y=y, z=z)


def compared_fields(item: MissionItem, autopilot: str, *, plane: bool = False) -> tuple[str, ...]:
    """The fields of ``item`` that ``autopilot`` keeps, so a read-back verifier compares exactly these.

    Always ``command``; the params the rule keeps; ``x``/``y``/``z`` (and the frame's
    meaning) for a stored location; on PX4 also ``autocontinue`` (ArduPilot always returns 1).
    """
    out = ["command"]
    if item.mission_type != MissionType.MISSION or autopilot != "ardupilot":
        out += ["autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z"]
        if item.frame in GLOBAL_FRAMES:
            out.append("frame")
        return tuple(out)
    rule = rule_for(item.command, autopilot, plane=plane)
    out += [f"param{i + 1}" for i, k in enumerate(rule.params) if k != "zero"]
    if rule.location:
        out += ["frame", "x", "y", "z"]
    else:
        out += [name for name, _keep in rule.extra]
    return tuple(out)


def check_item(item: MissionItem, autopilot: str) -> MavMissionResult | None:
    """The MISSION_ACK error ``autopilot`` answers for ``item``, or None when it takes it.

    ArduPilot refuses NaN (and inf) in every param but those of :data:`ARDUPILOT_NAN_OK`
    with ``MAV_MISSION_INVALID_PARAMn`` (``AP_Mission::sanity_check_params``).
    """
    if autopilot != "ardupilot" or item.mission_type != MissionType.MISSION:
        return None
    nan_ok = ARDUPILOT_NAN_OK.get(item.command, frozenset())
    for i, v in enumerate((item.param1, item.param2, item.param3, item.param4)):
        if math.isinf(v) or (math.isnan(v) and i not in nan_ok):
            return MavMissionResult(MavMissionResult.MAV_MISSION_INVALID_PARAM1 + i)
    return None


@dataclass(frozen=True, slots=True)
class Dropped:
    """A field an autopilot will not keep, found before upload."""

    seq: int
    command: int
    field: str
    value: float


def dropped_fields(items: tuple[MissionItem, ...], autopilot: str) -> list[Dropped]:
    """Params set to something else than 0/NaN that ``autopilot`` stores nowhere (ArduPilot's seq 0 skipped)."""
    out: list[Dropped] = []
    if autopilot != "ardupilot":
        return out
    for it in items:
        if it.seq == 0 or it.mission_type != MissionType.MISSION:
            continue
        rule = rule_for(it.command, autopilot)
        for i, keep in enumerate(rule.params):
            v = (it.param1, it.param2, it.param3, it.param4)[i]
            if keep == "zero" and math.isfinite(v) and v != 0:
                out.append(Dropped(it.seq, it.command, f"param{i + 1}", v))
    return out


def without_dropped(item: MissionItem, autopilot: str) -> MissionItem:
    """``item`` with the params ``autopilot`` does not keep set to 0 (NaN where NaN is what was sent)."""
    if autopilot != "ardupilot" or item.mission_type != MissionType.MISSION:
        return item
    rule = rule_for(item.command, autopilot)
    vals = [item.param1, item.param2, item.param3, item.param4]
    for i, keep in enumerate(rule.params):
        if keep == "zero" and math.isfinite(vals[i]):
            vals[i] = 0.0
    return replace(item, param1=vals[0], param2=vals[1], param3=vals[2], param4=vals[3])


__all__ = [
    "ARDUPILOT_RULES",
    "PX4_RULES",
    "Dropped",
    "Rule",
    "check_item",
    "compared_fields",
    "dropped_fields",
    "rule_for",
    "stored_item",
    "without_dropped",
]
