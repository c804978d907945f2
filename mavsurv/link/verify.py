"""Compare a mission read back from a vehicle with the one uploaded, as a ground station must (pure).

Shared by the pymavlink link and the MAVSDK backend.  Real autopilots do not echo
items bit for bit, so the comparison follows what the target keeps
(:mod:`mavsurv.mission.storage`, facts §1.6a/§1.6b):

* each command is compared on exactly the fields the autopilot keeps
  (:func:`~mavsurv.mission.storage.compared_fields`), against what it would give
  back for the item sent (:func:`~mavsurv.mission.storage.stored_item`): on
  ArduCopter a waypoint's hold time as whole seconds, its acceptance radius not at all;
  a NAV_LAND's param4 as its sign; altitudes in whole centimetres;
* the frame by meaning: ``GLOBAL_RELATIVE_ALT_INT`` (6) read back as
  ``GLOBAL_RELATIVE_ALT`` (3) is the same frame (x/y still degE7);
* ArduPilot's seq 0 is the vehicle's home and is not compared;
* numbers ArduPilot keeps must match its stored value exactly (as float32; NaN only
  with NaN); PX4's within float rounding (1e-3 + 1e-6 x |value|: it converts yaw to
  radians and back, inferred from ``mission_block``/``mavlink_mission.cpp``); lat/lon in
  degE7 exactly on ArduPilot (stored as int32), within 1 degE7 (1 cm) on PX4, which
  keeps them as double degrees; ArduPilot's altitude within its 1 cm storage step.

What is still caught: a changed coordinate, command, altitude, hold time, jump
target or repeat count, speed, and a lost or extra item.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from mavsurv.mission.items import MissionItem, same_frame
from mavsurv.mission.storage import compared_fields, f32, stored_item


def _same_number(a: float, b: float, *, exact: bool) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    fa, fb = f32(a), f32(b)
    if exact:
        return fa == fb
    # PX4 converts some params on the way (yaw to radians and back): float rounding only.
    return abs(fa - fb) <= 1e-3 + 1e-6 * max(abs(fa), abs(fb))


def item_differences(sent: MissionItem, got: MissionItem, *, ardupilot: bool) -> list[str]:
    """What differs between an uploaded item and its read-back, on the fields the autopilot keeps.

    Args:
        sent: the item uploaded.
        got: the item read back.
        ardupilot: the target is ArduPilot (its storage rules); otherwise PX4's.

    Returns:
        Human-readable differences ("param1 5.0 -> 4.0"), empty when the items match.
    """
    autopilot = "ardupilot" if ardupilot else "px4"
    if sent.command != got.command:
        return [f"command {sent.command} -> {got.command}"]
    want = stored_item(sent, autopilot)
    diffs: list[str] = []
    fields = compared_fields(sent, autopilot)
    for name in fields:
        a, b, w = getattr(sent, name), getattr(got, name), getattr(want, name)
        if name == "command":
            continue
        if name == "frame":
            if not same_frame(w, b):
                diffs.append(f"frame {a} -> {b}")
        elif name in ("x", "y") and "frame" in fields:
            continue  # a position: compared together below
        elif name == "z" and "frame" in fields and ardupilot:
            if not (math.isfinite(b) and abs(w - b) <= 0.0101):  # whole centimetres, float32 read-back
                diffs.append(f"z {a!r} -> {b!r}")
        elif name in ("autocontinue", "x", "y"):
            if w != b:
                diffs.append(f"{name} {a!r} -> {b!r}")
        elif not _same_number(w, b, exact=ardupilot):
            diffs.append(f"{name} {a!r} -> {b!r}")
    if "frame" in fields and "x" in fields:
        tol = 0 if ardupilot else 1
        if abs(want.x - got.x) > tol or abs(want.y - got.y) > tol:
            diffs.append(f"lat/lon {sent.x},{sent.y} -> {got.x},{got.y} (degE7)")
    if sent.mission_type != got.mission_type:
        diffs.append(f"mission_type {sent.mission_type} -> {got.mission_type}")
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
