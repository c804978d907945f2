"""What an autopilot keeps of an uploaded mission item, and what it gives back on download.

Pure tables (no pymavlink), shared by the emulator (which stores items through
them, so downloads return what the real autopilot returns) and by the read-back
verifier (which accepts a value equal to the one sent or to the one predicted here).
Every rule is *inferred from the source* named beside it, except where it says
"measured (facts §1.6a/§1.6b)"; the full tables are in docs/flying.md ("Read-back rules").

Sources read (the upstream snapshots were over the fetch tool's size limit, so the files
were read from the stored index):

* ``PX4``: ``src/modules/mavlink/mavlink_mission.cpp@002f10c5`` (PX4/PX4-Autopilot),
  ``MavlinkMissionManager::parse_mavlink_mission_item`` (upload) and
  ``format_mavlink_mission_item`` (download); ``mission_item_s`` in
  ``src/modules/navigator/navigation.h@cb157285`` (params[7] is a union with
  time_inside, acceptance_radius, loiter_radius, yaw; do_jump index int16, repeat
  count uint16, land_precision uint16, the flags are 1-bit fields); ``math::radians`` /
  ``degrees`` in ``src/lib/mathlib/math/Limits.hpp@25ed6b67`` and ``wrap_2pi`` in
  ``src/lib/matrix/matrix/helper_functions.hpp@03f836f7``, all float32.
* ``AP``: ``libraries/AP_Mission/AP_Mission.cpp`` and ``AP_Mission.h`` as copied in
  ``PrajwalSurwase1212/firmware-static-analysis-reports@443ec0f5`` (a recent ArduPilot
  tree: it has IMAGE_START_CAPTURE, VIDEO_*, JUMP_TAG): ``sanity_check_params``,
  ``mavlink_int_to_mission_cmd`` (upload), ``mission_cmd_to_mavlink_int`` (download),
  ``stored_in_location`` and the ``Content`` structs (the C type of each stored field).

A C float -> integer conversion truncates toward zero; an out-of-range (or NaN) value is
undefined behaviour in C++ and is modelled as ARM's VCVT does (saturate, NaN -> 0): not
measured.  A ``MISSION_ITEM_INT`` x/y (int32) stored into a uint8 wraps modulo 256 (an
integer conversion, defined).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from mavsurv.mission.items import GLOBAL_FRAMES, MavFrame, MavMissionResult, MissionItem, MissionType

#: How one field is kept.  ``f32`` as a float; ``zero`` not kept (0); ``u8``/``u16``/``i8``/``i16``
#: a C float -> integer conversion; ``m8`` an int32 -> uint8 conversion (modulo 256); ``flag`` 1 if > 0
#: else 0 (NaN 0); ``yaw`` PX4's degrees -> radians -> wrap to [0, 2 pi) -> degrees in float32;
#: ``unit`` ArduPilot's direction flag read back as -1 if < 0 else +1; ``dir`` NAV_LAND's
#: ``is_negative`` (<= -FLT_EPSILON) read back as -1/+1, NaN +1; ``radius`` ArduPilot's
#: ``uint16(fabsf(v))`` with the sign kept as a flag; ``turns``/``turns_radius`` LOITER_TURNS'
#: packing (fractions of a turn in 1/256, radii over 255 m in 10 m); ``vcount`` PX4's fence
#: vertex count ``uint16(v + 0.5f)``; ``i32f`` an int32 kept in a float32 and rounded back
#: (PX4's params[4]/[5]); ``mount`` read back as MAV_MOUNT_MODE_MAVLINK_TARGETING (2).
Keep = Literal["f32", "zero", "u8", "u16", "i8", "i16", "m8", "flag", "yaw", "unit", "dir", "radius", "turns",
               "turns_radius", "vcount", "i32f", "mount"]
_RANGES: dict[str, tuple[int, int]] = {"u8": (0, 255), "u16": (0, 65535), "i8": (-128, 127),
                                       "i16": (-32768, 32767)}
#: Kinds whose predicted value carries float32 rounding of a computation (not a plain copy).
INEXACT: frozenset[str] = frozenset({"yaw"})


@dataclass(frozen=True, slots=True)
class Rule:
    """What one autopilot keeps of one command.

    Args:
        params: how param1..param4 are kept (see :data:`Keep`).
        location: x/y/z are a stored position (the frame becomes relative or absolute).
        extra: for a command without location, how x, y and z are kept (others read back 0).
        source: the function (and file) the rule was read from.
    """

    params: tuple[Keep, Keep, Keep, Keep]
    location: bool = False
    extra: tuple[tuple[str, Keep], ...] = ()
    source: str = ""


_Z: Keep = "zero"
_F: tuple[Keep, Keep, Keep, Keep] = ("f32", "f32", "f32", "f32")
_AP = "inferred from AP_Mission.cpp mavlink_int_to_mission_cmd/mission_cmd_to_mavlink_int@443ec0f5"
_AP_LOC = _AP + " (stored_in_location: position as degE7, altitude in cm)"


def _ap(p: tuple[Keep, Keep, Keep, Keep], what: str, *, location: bool = False,
        extra: tuple[tuple[str, Keep], ...] = ()) -> Rule:
    return Rule(p, location=location, extra=extra, source=f"{_AP_LOC if location else _AP}: {what}")


#: ArduCopter (AP_Mission.h ``Content`` structs give the C type of every kept field).  Keyed by MAV_CMD id.
ARDUPILOT_RULES: dict[int, Rule] = {
    16: _ap(("u16", _Z, _Z, _Z), "Copter keeps the hold as uint16 p1 (measured: facts §1.6a)", location=True),
    17: _ap((_Z, _Z, "radius", _Z), "p1 = fabsf(param3), loiter_ccw = param3 < 0", location=True),
    18: _ap(("turns", _Z, "turns_radius", "flag"), "turns low byte, radius high byte, xtrack", location=True),
    19: _ap(("u16", _Z, "unit", "flag"), "p1 uint16, loiter_ccw -> param3 = -1/+1, xtrack", location=True),
    20: _ap((_Z, _Z, _Z, _Z), "nothing kept"),
    21: _ap(("u16", _Z, _Z, "dir"), "p1 uint16, is_negative(param4) -> -1/+1 (NaN: +1)", location=True),
    22: _ap(("u16", _Z, _Z, _Z), "p1 uint16 (minimum pitch)", location=True),
    31: _ap((_Z, "radius", _Z, "flag"), "p1 = fabsf(param2), loiter_ccw, xtrack", location=True),
    82: _ap(("u16", _Z, _Z, _Z), "Copter spline waypoint: p1 uint16 hold (Plane: UNSUPPORTED)", location=True),
    84: _ap((_Z, _Z, _Z, _Z), "VTOL take-off: position only", location=True),
    85: _ap(("u16", _Z, _Z, _Z), "VTOL land: p1 options", location=True),
    93: _ap(("f32", "i8", "i8", "i8"), "Navigation_Delay_Command: float seconds, int8 hour/min/sec"),
    112: _ap(("f32", _Z, _Z, _Z), "Conditional_Delay_Command: float seconds"),
    114: _ap(("f32", _Z, _Z, _Z), "Conditional_Distance_Command: float meters"),
    115: _ap(("f32", "f32", "i8", "u8"), "Yaw_Command: float angle/rate, int8 direction, uint8 relative"),
    177: _ap(("u16", "i16", _Z, _Z), "Jump_Command: uint16 target, int16 num_times (measured: facts §1.6a)"),
    178: _ap(("u8", "f32", "f32", _Z), "Change_Speed_Command: uint8 type, float speed/throttle (measured)"),
    179: _ap(("u16", _Z, _Z, _Z), "p1 uint16 (use current)", location=True),
    183: _ap(("u8", "u16", _Z, _Z), "Set_Servo_Command: uint8 channel, uint16 pwm"),
    184: _ap(("u8", "u16", "i16", "f32"), "Repeat_Servo_Command: uint8, uint16 pwm, int16 count, float time"),
    189: _ap((_Z, _Z, _Z, _Z), "DO_LAND_START: position only", location=True),
    193: _ap(("u16", _Z, _Z, _Z), "DO_PAUSE_CONTINUE: p1 uint16"),
    195: _ap(("u16", _Z, _Z, _Z), "p1 uint16 (gimbal device id)", location=True),
    197: _ap(("u16", _Z, _Z, _Z), "p1 uint16 (gimbal device id)"),
    201: _ap(("u16", _Z, _Z, _Z), "p1 uint16 (ROI mode)", location=True),
    203: _ap(("u8", "u8", "i8", "u8"), "Digicam_Control: uint8 session/zoom_pos, int8 zoom_step, uint8 "
            "focus_lock, uint8 shooting_cmd (x) and cmd_id (y)", extra=(("x", "m8"), ("y", "m8"))),
    205: _ap(("f32", "f32", "f32", _Z), "Mount_Control: float pitch/roll/yaw; z read back as 2",
             extra=(("z", "mount"),)),
    206: _ap(("f32", _Z, "u8", _Z), "Cam_Trigg_Distance: float meters, uint8 trigger (param3)"),
    207: _ap(("u16", _Z, _Z, _Z), "p1 uint16 (action)"),
    600: _ap(("u16", _Z, _Z, _Z), "JUMP_TAG: jump.target uint16"),
    601: _ap(("u16", "i16", _Z, _Z), "DO_JUMP_TAG: Jump_Command"),
    1000: _ap(("i8", "i16", "i8", "i8"), "gimbal_manager_pitchyaw_Command: int8 pitch, int16 yaw, int8 rates, "
              "uint8 flags (x), uint8 gimbal_id (z)", extra=(("x", "m8"), ("z", "u8"))),
    2000: _ap(("u8", "f32", "u16", "u16"), "image_start_capture_Command: uint8 instance, float interval, "
              "uint16 total and start seq"),
    2001: _ap(("u16", _Z, _Z, _Z), "p1 uint16"),
    3000: _ap(("u8", _Z, _Z, _Z), "Do_VTOL_Transition: uint8 target_state"),
    2500: _ap(("u8", _Z, _Z, _Z), "video_start_capture_Command: uint8 video_stream_id"),
    2501: _ap(("u8", _Z, _Z, _Z), "video_stop_capture_Command: uint8 video_stream_id"),
}
#: ArduPlane's waypoint: acceptance radius and pass-by distance as bytes of one uint16 (measured: facts §1.6a).
ARDUPLANE_WAYPOINT = _ap((_Z, "u8", "u8", _Z), "Plane: MIN(0xFF, uint16(p2/p3)) in one p1", location=True)
#: ArduPilot accepts NaN only in these params (``sanity_check_params``): command -> 0-based indices.
ARDUPILOT_NAN_OK: dict[int, frozenset[int]] = {16: frozenset({3}), 17: frozenset({3}), 21: frozenset({3}),
                                               22: frozenset({3}), 84: frozenset({3}), 85: frozenset({2, 3})}
#: ``LOCATION_ALT_MAX_M``: ArduPilot refuses a stored altitude of this magnitude or more (INVALID_PARAM7).
AP_ALT_MAX_M = 83000.0

_PX4 = "inferred from mavlink_mission.cpp parse_mavlink_mission_item/format_mavlink_mission_item@002f10c5"
_XYZ: tuple[tuple[str, Keep], ...] = (("x", "i32f"), ("y", "i32f"), ("z", "f32"))


def _px4(p: tuple[Keep, Keep, Keep, Keep], what: str, *, location: bool = True) -> Rule:
    return Rule(p, location=location, extra=() if location else _XYZ, source=f"{_PX4}: {what}")


#: PX4, positional commands (a global frame): format_mavlink_mission_item zeroes params 1-4, then sets these.
PX4_POSITIONAL: dict[int, Rule] = {
    16: _px4(("f32", "f32", _Z, "yaw"), "time_inside, acceptance_radius, yaw (pass radius dropped)"),
    17: _px4((_Z, _Z, "f32", "yaw"), "loiter_radius, yaw"),
    19: _px4(("f32", "flag", "f32", "flag"), "time_inside, force_heading (p2 > 0), loiter_radius, "
             "loiter_exit_xtrack (p4 > 0)"),
    21: _px4((_Z, "u16", _Z, "yaw"), "land_precision (uint16), yaw; abort altitude dropped"),
    22: _px4((_Z, _Z, _Z, "yaw"), "yaw; pitch dropped"),
    31: _px4(("flag", "f32", _Z, "flag"), "force_heading, loiter_radius, loiter_exit_xtrack"),
    84: _px4((_Z, _Z, _Z, "yaw"), "VTOL take-off: yaw"),
    85: _px4((_Z, _Z, _Z, "yaw"), "VTOL land: yaw"),
    195: _px4((_Z, _Z, _Z, _Z), "not in the format switch: params 0, position kept"),
    201: _px4((_Z, _Z, _Z, _Z), "DO_SET_ROI with a location (p1 3 or 0 accepted): params 0"),
    5000: _px4((_Z, _Z, _Z, _Z), "fence return point"),
    5001: _px4(("vcount", _Z, _Z, _Z), "vertex_count = uint16(p1 + 0.5f)"),
    5002: _px4(("vcount", _Z, _Z, _Z), "vertex_count = uint16(p1 + 0.5f)"),
    5003: _px4(("f32", _Z, _Z, _Z), "circle_radius"),
    5004: _px4(("f32", _Z, _Z, _Z), "circle_radius"),
    5100: _px4((_Z, _Z, _Z, _Z), "rally point"),
}
#: PX4, commands without position (MAV_FRAME_MISSION): params[0..6] stored and given back as sent.
PX4_MISSION_FRAME: dict[int, Rule] = {
    cmd: _px4(_F, "params[0..6] kept (float32; x/y through a float)", location=False)
    for cmd in (20, 93, 112, 114, 178, 179, 187, 189, 196, 197, 200, 201, 203, 204, 205, 206, 211, 214, 260, 530,
                532, 534, 1000, 1001, 2000, 2001, 2003, 2500, 2501, 3000, 42600)
}
PX4_MISSION_FRAME[177] = _px4(("i16", "u16", "f32", "f32"), "do_jump_mission_index int16, repeat count uint16",
                              location=False)
#: Everything PX4 keeps: positional rules, then the MISSION-frame ones (DO_SET_ROI has both).
PX4_RULES: dict[int, Rule] = {**PX4_MISSION_FRAME, **PX4_POSITIONAL}


def f32(v: float) -> float:
    """The value as a float32 field carries it (NaN stays NaN; beyond float32 becomes inf)."""
    if not math.isfinite(v):
        return v
    try:
        return float(struct.unpack("<f", struct.pack("<f", v))[0])
    except OverflowError:
        return math.copysign(math.inf, v)


def c_int(v: float, kind: str) -> int:
    """A C float -> integer conversion into ``kind`` (u8/u16/i8/i16/i32): truncate, saturate, NaN -> 0."""
    lo, hi = _RANGES.get(kind, (-(2**31), 2**31 - 1))
    if math.isnan(v):
        return 0
    if math.isinf(v):
        return hi if v > 0 else lo
    return max(lo, min(hi, int(v)))


def px4_yaw(deg: float) -> float:
    """PX4's yaw round trip: ``degrees(wrap_2pi(radians(p4)))`` in float32 (NaN stays NaN)."""
    with np.errstate(all="ignore"):
        r = np.float32(deg) * (np.float32(math.pi) / np.float32(180))
        two_pi = np.float32(2 * math.pi)
        if not (np.float32(0) <= r < two_pi):
            r = r - two_pi * np.floor(r * (np.float32(1) / two_pi))
        return float(r * (np.float32(180) / np.float32(math.pi)))


def _turns(v: float) -> float:
    w = f32(v)
    frac = 0 < w < 1
    low = c_int(min(255.0, f32(w * 256.0) if frac else w), "u16") & 0xFF
    return f32(low / 256.0) if frac else float(low)


def _turns_radius(v: float) -> float:
    w = abs(f32(v))
    r = float(c_int(w, "u8")) if w <= 255 else float(c_int(min(255.0, w * 0.1), "u8")) * 10
    return -r if f32(v) < 0 else r


def kept(v: float, keep: Keep) -> float:
    """What a field sent as ``v`` reads back as, kept as ``keep``."""
    w = f32(v)
    if keep in ("f32", "i32f"):
        return float(round(w)) if keep == "i32f" and math.isfinite(w) else w
    if keep in _RANGES:
        return float(c_int(w, keep))
    simple = {"zero": 0.0, "mount": 2.0, "flag": 1.0 if w > 0 else 0.0, "unit": -1.0 if w < 0 else 1.0,
              "dir": -1.0 if w <= -1.1920929e-07 else 1.0}
    if keep in simple:
        return simple[keep]
    if keep == "m8":
        return float(int(v) & 0xFF)
    if keep == "yaw":
        return px4_yaw(w)
    if keep == "radius":
        r = float(c_int(abs(w), "u16"))
        return -r if w < 0 else r
    if keep == "vcount":
        return float(c_int(f32(w + 0.5), "u16"))
    return _turns(w) if keep == "turns" else _turns_radius(w)


def rule_for(command: int, autopilot: str, *, plane: bool = False, frame: int = MavFrame.MISSION) -> Rule | None:
    """The storage rule of ``command`` on ``autopilot`` ("ardupilot"; anything else is PX4's), None if refused.

    On PX4 the frame decides (``parse_mavlink_mission_item`` has a global-frame and a MISSION-frame list).
    """
    if autopilot == "ardupilot":
        return ARDUPLANE_WAYPOINT if plane and command == 16 else ARDUPILOT_RULES.get(command)
    table = PX4_POSITIONAL if frame in GLOBAL_FRAMES else PX4_MISSION_FRAME
    return table.get(command)


def alt_cm(z: float) -> int:
    """ArduPilot's stored altitude: ``int32(z * 100.0f)`` in float32 arithmetic, centimetres."""
    return c_int(f32(f32(z) * 100.0), "i32")


def _ap_alt_m(cm: int) -> float:
    """ArduPilot's read-back altitude: ``alt * 0.01f`` (mission_cmd_to_mavlink_int), in float32."""
    return float(np.float32(cm) * np.float32(0.01))


def _frame_back(frame: int, autopilot: str) -> int:
    """The frame a stored position comes back in (ArduPilot: without _INT; PX4: with _INT, terrain refused)."""
    relative = frame in (MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT)
    if autopilot == "ardupilot":
        if frame in (MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT):
            return MavFrame.GLOBAL_TERRAIN_ALT
        return MavFrame.GLOBAL_RELATIVE_ALT if relative else MavFrame.GLOBAL
    return MavFrame.GLOBAL_RELATIVE_ALT_INT if relative else MavFrame.GLOBAL_INT


def stored_item(item: MissionItem, autopilot: str, *, plane: bool = False) -> MissionItem:
    """What ``autopilot`` gives back on download for ``item`` uploaded as it is (check :func:`check_item` first).

    ArduPilot's fence and rally items (AC_PolyFence_loader, AP_Rally: not read) are returned as sent, at float32.
    """
    wire = replace(item, param1=f32(item.param1), param2=f32(item.param2), param3=f32(item.param3),
                   param4=f32(item.param4), z=f32(item.z))
    if autopilot == "ardupilot" and item.mission_type != MissionType.MISSION:
        return wire
    rule = rule_for(item.command, autopilot, plane=plane, frame=item.frame)
    if rule is None:
        return wire  # refused on upload (check_item): never stored
    p = [kept(v, k) for v, k in zip((item.param1, item.param2, item.param3, item.param4), rule.params, strict=True)]
    ardupilot = autopilot == "ardupilot"
    if rule.location:
        # PX4 reads a fence point back into a zeroed mission_item_s: altitude_is_relative false (send_mission_item).
        fence = item.mission_type == MissionType.FENCE and not ardupilot
        frame = MavFrame.GLOBAL_INT if fence else _frame_back(item.frame, autopilot)
        z = _ap_alt_m(alt_cm(item.z)) if ardupilot else f32(item.z)
        x, y = item.x, item.y
    else:
        # ArduPilot zero-initialises the packet (frame 0 = GLOBAL); PX4 keeps MAV_FRAME_MISSION.
        frame = MavFrame.GLOBAL if ardupilot else MavFrame.MISSION
        keep = dict(rule.extra)
        x = int(kept(float(item.x), keep["x"])) if "x" in keep else 0
        y = int(kept(float(item.y), keep["y"])) if "y" in keep else 0
        z = kept(item.z, keep["z"]) if "z" in keep else 0.0
    return replace(item, frame=frame, current=0, autocontinue=1 if ardupilot else item.autocontinue,
                   param1=p[0], param2=p[1], param3=p[2], param4=p[3], x=x, y=y, z=z)


def inexact_fields(item: MissionItem, autopilot: str, *, plane: bool = False) -> frozenset[str]:
    """Fields whose predicted read-back is a float32 computation (PX4's yaw), not a copy.

    The last bits of such a value depend on the compiler (fused multiply-add on ARM), so a
    verifier should allow a few float32 steps there (exact elsewhere).
    """
    if autopilot == "ardupilot" and item.mission_type != MissionType.MISSION:
        return frozenset()
    rule = rule_for(item.command, autopilot, plane=plane, frame=item.frame)
    if rule is None:
        return frozenset()
    return frozenset(f"param{i + 1}" for i, k in enumerate(rule.params) if k in INEXACT)


def _px4_check(item: MissionItem) -> MavMissionResult | None:
    if item.frame not in (0, 2, 3, 5, 6):  # parse_mavlink_mission_item: GLOBAL(_INT), RELATIVE_ALT(_INT), MISSION
        return MavMissionResult.MAV_MISSION_UNSUPPORTED_FRAME
    if rule_for(item.command, "px4", frame=item.frame) is None:
        return MavMissionResult.MAV_MISSION_UNSUPPORTED  # the switch's default case
    if item.command == 201:  # DO_SET_ROI: (int)param1 must be LOCATION/NONE (global) or NONE/WPNEXT/WPINDEX
        mode = c_int(f32(item.param1), "i32")
        if mode not in ((0, 3) if item.frame in GLOBAL_FRAMES else (0, 1, 2)):
            return MavMissionResult.MAV_MISSION_INVALID_PARAM1
    return None


def check_item(item: MissionItem, autopilot: str, *, plane: bool = False) -> MavMissionResult | None:
    """The MISSION_ACK error ``autopilot`` answers for ``item``, or None when it takes it.

    PX4 (``parse_mavlink_mission_item``): a frame other than GLOBAL(_INT), GLOBAL_RELATIVE_ALT(_INT) or
    MISSION is UNSUPPORTED_FRAME; a command outside the list of its frame's branch is UNSUPPORTED;
    DO_SET_ROI with another mode is INVALID_PARAM1.  Fence and rally items follow the same parser.
    ArduPilot (``sanity_check_params``, ``mavlink_int_to_mission_cmd``): NaN (except in
    :data:`ARDUPILOT_NAN_OK`) or inf in a param is INVALID_PARAMn, an unknown command UNSUPPORTED, a
    latitude/longitude beyond ±90°/±180° INVALID_PARAM5_X/6_Y, a stored altitude NaN or beyond 83 km
    INVALID_PARAM7; Plane refuses NAV_SPLINE_WAYPOINT.
    """
    if autopilot != "ardupilot":
        return _px4_check(item)
    if item.mission_type != MissionType.MISSION:
        return None
    nan_ok = ARDUPILOT_NAN_OK.get(item.command, frozenset())
    for i, v in enumerate((item.param1, item.param2, item.param3, item.param4)):
        if math.isinf(v) or (math.isnan(v) and i not in nan_ok):
            return MavMissionResult(MavMissionResult.MAV_MISSION_INVALID_PARAM1 + i)
    rule = rule_for(item.command, autopilot, plane=plane)
    if rule is None or (plane and item.command == 82):
        return MavMissionResult.MAV_MISSION_UNSUPPORTED
    if rule.location and abs(item.x) > 900_000_000:  # check_lat / check_lng, in any frame
        return MavMissionResult.MAV_MISSION_INVALID_PARAM5_X
    if rule.location and abs(item.y) > 1_800_000_000:
        return MavMissionResult.MAV_MISSION_INVALID_PARAM6_Y
    if rule.location and not (math.isfinite(item.z) and abs(f32(item.z)) < AP_ALT_MAX_M):
        return MavMissionResult.MAV_MISSION_INVALID_PARAM7
    return None


@dataclass(frozen=True, slots=True)
class Dropped:
    """A field an autopilot will not keep, found before upload."""

    seq: int
    command: int
    field: str
    value: float


def dropped_fields(items: tuple[MissionItem, ...], autopilot: str) -> list[Dropped]:
    """Params set to something else than 0/NaN that ArduPilot stores nowhere (its seq 0 skipped; PX4: none listed)."""
    out: list[Dropped] = []
    if autopilot != "ardupilot":
        return out
    for it in items:
        rule = rule_for(it.command, autopilot)
        if it.seq == 0 or it.mission_type != MissionType.MISSION or rule is None:
            continue
        for i, keep in enumerate(rule.params):
            v = (it.param1, it.param2, it.param3, it.param4)[i]
            if keep == "zero" and math.isfinite(v) and v != 0:
                out.append(Dropped(it.seq, it.command, f"param{i + 1}", v))
    return out


def without_dropped(item: MissionItem, autopilot: str) -> MissionItem:
    """``item`` with the params ArduPilot does not keep set to 0 (NaN where NaN is what was sent)."""
    rule = rule_for(item.command, autopilot)
    if autopilot != "ardupilot" or item.mission_type != MissionType.MISSION or rule is None:
        return item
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
    "dropped_fields",
    "inexact_fields",
    "kept",
    "px4_yaw",
    "rule_for",
    "stored_item",
    "without_dropped",
]
