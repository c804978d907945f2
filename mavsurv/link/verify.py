"""Compare a mission read back from a vehicle with the one uploaded (pure: no pymavlink).

Shared by the pymavlink link and the MAVSDK backend.  Real autopilots do not
echo items bit for bit, so the comparison tolerates what they are known to change:

* the frame: a vehicle may report ``GLOBAL_RELATIVE_ALT_INT`` (6) as
  ``GLOBAL_RELATIVE_ALT`` (3) — same meaning, x/y still degE7 (QGC and MAVProxy do this);
  frames of items that carry no position are not compared at all;
* ArduPilot's seq 0: the vehicle overwrites it with its home position;
* float rounding: params and altitude are float32 on the wire and ArduPilot
  packs several into integers (hold time in whole seconds, radii in metres),
  so numbers match within ``abs_tol + rel_tol * |value|`` and, for ArduPilot,
  within 1 for param1..4; ArduPilot also returns 0 for params it does not store (NaN sent);
* lat/lon: within 1 degE7 (1 cm).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

from mavsurv.mission.items import (
    GLOBAL_FRAMES,
    POSITION_COMMANDS,
    MissionItem,
    same_frame,
)

_PARAM_NAMES = ("param1", "param2", "param3", "param4")


def _f32(v: float) -> float:
    """The value as the wire's float32 carries it."""
    if not math.isfinite(v):
        return v
    try:
        return float(struct.unpack("<f", struct.pack("<f", v))[0])
    except OverflowError:
        return v


def _close(a: float, b: float, *, loose: bool, ardupilot: bool) -> bool:
    if math.isnan(a) or math.isnan(b):
        if math.isnan(a) and math.isnan(b):
            return True
        # ArduPilot keeps no storage for some params and answers 0 for a NaN sent.
        other = b if math.isnan(a) else a
        return ardupilot and other == 0.0
    fa, fb = _f32(a), _f32(b)
    tol = 1e-3 + 1e-6 * max(abs(fa), abs(fb))
    if loose:
        tol = max(tol, 1.0)
    return abs(fa - fb) <= tol


def item_differences(sent: MissionItem, got: MissionItem, *, ardupilot: bool) -> list[str]:
    """What differs between an uploaded item and its read-back, beyond the tolerated changes.

    Args:
        sent: the item uploaded.
        got: the item read back.
        ardupilot: apply ArduPilot's known packing of params.

    Returns:
        Human-readable differences, empty when the items match.
    """
    diffs: list[str] = []
    if sent.command != got.command:
        diffs.append(f"command {sent.command} -> {got.command}")
        return diffs
    positioned = sent.frame in GLOBAL_FRAMES or sent.command in POSITION_COMMANDS
    if positioned and not same_frame(sent.frame, got.frame):
        diffs.append(f"frame {sent.frame} -> {got.frame}")
    if sent.autocontinue != got.autocontinue:
        diffs.append(f"autocontinue {sent.autocontinue} -> {got.autocontinue}")
    if sent.mission_type != got.mission_type:
        diffs.append(f"mission_type {sent.mission_type} -> {got.mission_type}")
    for name in _PARAM_NAMES:
        a, b = getattr(sent, name), getattr(got, name)
        if not _close(a, b, loose=ardupilot, ardupilot=ardupilot):
            diffs.append(f"{name} {a!r} -> {b!r}")
    if sent.frame in GLOBAL_FRAMES:
        if abs(sent.x - got.x) > 1 or abs(sent.y - got.y) > 1:
            diffs.append(f"lat/lon {sent.x},{sent.y} -> {got.x},{got.y} (degE7)")
    elif not (_close(float(sent.x), float(got.x), loose=ardupilot, ardupilot=ardupilot)
              and _close(float(sent.y), float(got.y), loose=ardupilot, ardupilot=ardupilot)):
        diffs.append(f"x/y {sent.x},{sent.y} -> {got.x},{got.y}")
    if not _close(sent.z, got.z, loose=False, ardupilot=ardupilot):
        diffs.append(f"z {sent.z!r} -> {got.z!r}")
    return diffs


def mission_differences(
    sent: Sequence[MissionItem], got: Sequence[MissionItem], *, home_slot: bool, ardupilot: bool
) -> list[str]:
    """Differences between an uploaded item list and its read-back.

    Args:
        sent: items uploaded (one mission type).
        got: items read back.
        home_slot: seq 0 is the vehicle's home (ArduPilot missions) and is not compared.
        ardupilot: apply ArduPilot's known packing of params.

    Returns:
        One line per difference ("count 5 -> 4", "item 3: z 30.0 -> 25.0"), empty when they match.
    """
    if len(sent) != len(got):
        return [f"count {len(sent)} -> {len(got)}"]
    out: list[str] = []
    for a, b in zip(sent, got, strict=True):
        if home_slot and a.seq == 0:
            continue
        d = item_differences(a, b, ardupilot=ardupilot)
        if d:
            out.append(f"item {a.seq}: " + ", ".join(d))
    return out
