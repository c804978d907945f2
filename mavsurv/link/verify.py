"""Compare a mission read back from a vehicle with the one uploaded, as a ground station must (pure).

Shared by the pymavlink link and the MAVSDK backend.  Real autopilots do not echo
items bit for bit (:mod:`mavsurv.mission.storage`, inferred from PX4's
``mavlink_mission.cpp`` and ArduPilot's ``AP_Mission.cpp``; ArduCopter's table
measured, facts §1.6a), and a vehicle that does echo them is not wrong either.  So every
field read back must equal **the value sent or the value the storage rule predicts**:

* numbers as float32 (the wire's type), NaN only equal to NaN;
* PX4's yaw (param4 of positional items: degrees -> radians -> wrapped to [0, 360) -> degrees
  in float32) within 4 float32 steps of the prediction, since the compiler may fuse the
  multiply-adds (:func:`~mavsurv.mission.storage.inexact_fields`); everything else exactly;
* the frame by meaning: ``GLOBAL_RELATIVE_ALT_INT`` (6) read back as ``GLOBAL_RELATIVE_ALT`` (3)
  is the same frame (x/y still degE7); lat/lon and other integers exactly;
* ArduPilot's seq 0 is the vehicle's home and is not compared.

A difference reads ``item 23: param4 sent nan, expected 1.0, got 0.0``.  What is still
caught: a changed coordinate, command, altitude, hold time, jump target or repeat count,
speed, and a lost or extra item.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mavsurv.mission.items import MissionItem, same_frame
from mavsurv.mission.storage import f32, inexact_fields, stored_item

#: Float32 steps allowed between a predicted PX4 yaw and the one read back.
YAW_ULPS = 4
_NUMBERS = ("param1", "param2", "param3", "param4", "z")


def same_number(a: float, b: float, *, ulps: int = 0) -> bool:
    """``a`` and ``b`` as float32 are equal (NaN only with NaN), or within ``ulps`` float32 steps."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    fa, fb = f32(a), f32(b)
    if fa == fb or ulps == 0:
        return fa == fb
    step = float(np.spacing(np.float32(max(abs(fa), abs(fb)))))
    return abs(fa - fb) <= ulps * step


def item_differences(sent: MissionItem, got: MissionItem, *, ardupilot: bool) -> list[str]:
    """What differs between an uploaded item and its read-back: fields equal neither to what was sent
    nor to what the autopilot's storage rule predicts.

    Args:
        sent: the item uploaded.
        got: the item read back.
        ardupilot: the target is ArduPilot (its storage rules); otherwise PX4's.

    Returns:
        Human-readable differences ("param1 sent 5.0, expected 5.0, got 4.0"), empty when the items match.
    """
    autopilot = "ardupilot" if ardupilot else "px4"
    if sent.command != got.command:
        return [f"command sent {sent.command}, got {got.command}"]
    want = stored_item(sent, autopilot)
    loose = inexact_fields(sent, autopilot)
    diffs: list[str] = []
    if not (same_frame(sent.frame, got.frame) or same_frame(want.frame, got.frame)):
        diffs.append(f"frame sent {sent.frame}, expected {want.frame}, got {got.frame}")
    if got.autocontinue not in (sent.autocontinue, want.autocontinue):
        diffs.append(f"autocontinue sent {sent.autocontinue}, expected {want.autocontinue}, got {got.autocontinue}")
    for name in _NUMBERS:
        a, w, b = getattr(sent, name), getattr(want, name), getattr(got, name)
        ulps = YAW_ULPS if name in loose else 0
        if not (same_number(a, b) or same_number(w, b, ulps=ulps)):
            diffs.append(f"{name} sent {a!r}, expected {w!r}, got {b!r}")
    if (got.x, got.y) not in ((sent.x, sent.y), (want.x, want.y)):
        diffs.append(f"x/y sent {sent.x},{sent.y}, expected {want.x},{want.y}, got {got.x},{got.y}")
    if sent.mission_type != got.mission_type:
        diffs.append(f"mission_type sent {sent.mission_type}, got {got.mission_type}")
    return diffs


def mission_differences(
    sent: Sequence[MissionItem], got: Sequence[MissionItem], *, home_slot: bool, ardupilot: bool
) -> list[str]:
    """Differences between an uploaded item list and its read-back.

    Args:
        sent: items uploaded (one mission type).
        got: items read back.
        home_slot: seq 0 is the vehicle's home (ArduPilot missions) and is not compared.
        ardupilot: compare by ArduPilot's storage rules (else PX4's).

    Returns:
        One line per difference ("count 5 -> 4", "item 3: z sent 30.0, expected 30.0, got 25.0"),
        empty when they match.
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
