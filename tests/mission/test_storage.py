"""What each autopilot keeps of each command (mavsurv.mission.storage), rule by rule (facts §1.6a, §1.6b)."""

from __future__ import annotations

import math

import pytest

from mavsurv.mission.items import MavFrame, MavMissionResult, MissionItem, deg_to_e7
from mavsurv.mission.storage import (
    ARDUPILOT_RULES,
    PX4_RULES,
    alt_cm,
    check_item,
    compared_fields,
    dropped_fields,
    stored_item,
    without_dropped,
)

NAN = math.nan
LAT, LON = deg_to_e7(47.3977419), deg_to_e7(8.5455945)


def _item(cmd: int, p: tuple[float, float, float, float], *, frame: int = MavFrame.GLOBAL_RELATIVE_ALT_INT,
          x: int = LAT, y: int = LON, z: float = 20.37, autocontinue: int = 1) -> MissionItem:
    return MissionItem(seq=3, command=cmd, frame=frame, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                       x=x, y=y, z=z, autocontinue=autocontinue)


def _params(it: MissionItem) -> tuple[float | None, ...]:
    return tuple(None if math.isnan(v) else v for v in (it.param1, it.param2, it.param3, it.param4))


# (command, params sent, frame sent, params ArduCopter gives back) -- facts §1.6a, AP_Mission.cpp
ARDUPILOT_CASES = [
    (16, (3.75, 2.5, 1.0, NAN), 6, (3.0, 0.0, 0.0, 0.0)),      # waypoint: whole-second hold only
    (16, (70000.0, 0.0, 0.0, 90.0), 6, (65535.0, 0.0, 0.0, 0.0)),  # uint16 saturates
    (21, (12.9, 1.0, 2.0, NAN), 6, (12.0, 0.0, 0.0, 1.0)),     # land: NaN yaw reads back +1
    (21, (0.0, 0.0, 0.0, -30.0), 6, (0.0, 0.0, 0.0, -1.0)),    # land: only the sign of param4
    (22, (15.6, 3.0, 4.0, NAN), 6, (15.0, 0.0, 0.0, 0.0)),     # takeoff: integer param1
    (20, (1.0, 2.0, 3.0, 4.0), 2, (0.0, 0.0, 0.0, 0.0)),       # RTL keeps nothing
    (19, (30.5, 0.0, -5.0, 2.0), 6, (30.0, 0.0, -1.0, 1.0)),   # loiter time: sign of p3, p4 > 0
    (19, (10.0, 0.0, 5.0, 0.0), 6, (10.0, 0.0, 1.0, 0.0)),
    (177, (3.0, -1.0, 7.0, 8.0), 2, (3.0, -1.0, 0.0, 0.0)),    # jump: target, repeat (-1 forever)
    (177, (2.0, 40000.0, 0.0, 0.0), 2, (2.0, 32767.0, 0.0, 0.0)),  # repeat is int16
    (178, (1.0, 4.25, -1.0, 9.0), 2, (1.0, 4.25, -1.0, 0.0)),  # change speed: p1 uint8, p2/p3 float
    (195, (1.0, 2.0, 3.0, 4.0), 6, (1.0, 0.0, 0.0, 0.0)),      # ROI location: gimbal id + location
    (197, (1.0, 2.0, 3.0, 4.0), 2, (1.0, 0.0, 0.0, 0.0)),      # ROI none: gimbal id
    (203, (1.0, 2.0, 3.0, 4.0), 2, (1.0, 2.0, 3.0, 4.0)),      # digicam control: params 1-4
    (205, (-45.0, 0.0, 90.0, 7.0), 2, (-45.0, 0.0, 90.0, 0.0)),  # mount control: pitch, roll, yaw
    (1000, (-30.0, 10.0, 5.0, 6.0), 2, (-30.0, 10.0, 5.0, 6.0)),  # gimbal manager pitch/yaw
    (2000, (0.0, 0.0, 1.0, 0.0), 2, (0.0, 0.0, 1.0, 0.0)),     # image start capture
    (207, (1.0, 5.0, 0.0, 0.0), 2, (1.0, 0.0, 0.0, 0.0)),      # fence enable: param1
]


@pytest.mark.parametrize(("cmd", "sent", "frame", "back"), ARDUPILOT_CASES)
def test_ardupilot_keeps_what_ap_mission_packs(cmd, sent, frame, back) -> None:
    it = _item(cmd, sent, frame=frame, autocontinue=0)
    got = stored_item(it, "ardupilot")
    assert _params(got) == back
    assert got.command == cmd and got.autocontinue == 1  # every read-back item autocontinues
    if ARDUPILOT_RULES[cmd].location:
        # degE7 kept, altitude in whole centimetres, frame 6 comes back as 3
        assert (got.x, got.y, got.frame) == (LAT, LON, 3 if frame == 6 else 0)
        assert got.z == pytest.approx(20.37, abs=1e-5)
    else:
        assert got.frame == MavFrame.MISSION


def test_ardupilot_altitude_is_whole_centimetres_and_frames_lose_int() -> None:
    assert alt_cm(20.379) == 2037  # truncated, as the C conversion does
    assert alt_cm(-3.5) == -350
    got = stored_item(_item(16, (0, 0, 0, 0), z=20.379), "ardupilot")
    assert got.z == pytest.approx(20.37, abs=1e-6)
    assert stored_item(_item(16, (0, 0, 0, 0), frame=MavFrame.GLOBAL_INT), "ardupilot").frame == 0
    assert stored_item(_item(16, (0, 0, 0, 0), frame=MavFrame.GLOBAL_TERRAIN_ALT_INT), "ardupilot").frame == 10


def test_ardupilot_digicam_keeps_x_and_y_as_small_integers() -> None:
    got = stored_item(_item(203, (0, 0, 0, 0), frame=MavFrame.MISSION, x=1, y=7, z=3.0), "ardupilot")
    assert (got.x, got.y, got.z) == (1, 7, 0.0)


def test_ardupilot_refuses_nan_where_ap_mission_does() -> None:
    assert check_item(_item(16, (0, 0, 0, NAN)), "ardupilot") is None  # waypoint yaw may be NaN
    assert check_item(_item(22, (0, 0, 0, NAN)), "ardupilot") is None
    assert check_item(_item(16, (NAN, 0, 0, 0)), "ardupilot") == MavMissionResult.MAV_MISSION_INVALID_PARAM1
    assert check_item(_item(178, (1, 5, -1, NAN), frame=2), "ardupilot") == MavMissionResult.MAV_MISSION_INVALID_PARAM4
    assert check_item(_item(178, (1, 5, -1, NAN), frame=2), "px4") is None


@pytest.mark.parametrize("cmd", sorted(PX4_RULES))
def test_px4_gives_back_what_was_sent(cmd: int) -> None:
    it = _item(cmd, (3.75, 2.5, 1.0, NAN), autocontinue=0, z=20.25)  # float32-exact values
    got = stored_item(it, "px4")
    assert got == it  # facts §1.6b: identical read-back (no home item either)
    assert "param2" in compared_fields(it, "px4") and "autocontinue" in compared_fields(it, "px4")


def test_compared_fields_are_what_is_kept() -> None:
    wp = _item(16, (3.75, 2.5, 0, NAN))
    assert compared_fields(wp, "ardupilot") == ("command", "param1", "frame", "x", "y", "z")
    assert compared_fields(_item(177, (3, 2, 0, 0), frame=2), "ardupilot") == ("command", "param1", "param2")
    assert compared_fields(_item(20, (0, 0, 0, 0), frame=2), "ardupilot") == ("command",)


def test_dropped_fields_name_what_a_copter_cannot_keep() -> None:
    items = (_item(16, (0, 0, 0, 0)), _item(16, (5.0, 3.75, 0, NAN)), _item(21, (0, 0, 0, NAN)))
    items = tuple(MissionItem(**{**it.wire_fields(), "seq": i}) for i, it in enumerate(items))
    found = dropped_fields(items, "ardupilot")
    assert [(d.seq, d.command, d.field, d.value) for d in found] == [(1, 16, "param2", 3.75)]
    assert dropped_fields(items, "px4") == []
    clean = without_dropped(items[1], "ardupilot")
    assert (clean.param1, clean.param2) == (5.0, 0.0) and math.isnan(clean.param4)
