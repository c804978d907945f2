"""What each autopilot keeps of each command (mavsurv.mission.storage), rule by rule.

The expected values are literals worked out by hand from the source each rule cites
(PX4 ``mavlink_mission.cpp`` parse/format_mavlink_mission_item, ArduPilot ``AP_Mission.cpp``
mavlink_int_to_mission_cmd/mission_cmd_to_mavlink_int and the ``AP_Mission.h`` struct
types), not recomputed by the module: fractional, negative and NaN values for every
command mavsurv emits or imports (the MavCmd list), on both autopilots.
"""

from __future__ import annotations

import math

import pytest

from mavsurv.mission.items import MavCmd, MavFrame, MavMissionResult, MissionItem, MissionType, deg_to_e7
from mavsurv.mission.storage import alt_cm, check_item, dropped_fields, stored_item, without_dropped

NAN = math.nan
LAT, LON = deg_to_e7(47.3977419), deg_to_e7(8.5455945)
R = MavMissionResult
S = (2.75, -3.5, -45.75, -90.5)  # float32-exact fractions, negative


def _item(cmd: int, p: tuple[float, float, float, float], *, frame: int = MavFrame.GLOBAL_RELATIVE_ALT_INT,
          x: int = LAT, y: int = LON, z: float = 20.379, autocontinue: int = 0,
          mission_type: int = MissionType.MISSION) -> MissionItem:
    return MissionItem(seq=3, command=cmd, frame=frame, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                       x=x, y=y, z=z, autocontinue=autocontinue, mission_type=mission_type)


def _params(it: MissionItem) -> tuple[float | None, ...]:
    return tuple(None if math.isnan(v) else v for v in (it.param1, it.param2, it.param3, it.param4))


M = MavFrame.MISSION
# (command, params sent, frame sent, params ArduCopter gives back); positions: x/y kept, z in whole cm
ARDUPILOT_LOCATED = [
    (16, S, (2.0, 0.0, 0.0, 0.0)),                          # hold uint16 only (measured, facts §1.6a)
    (16, (70000.0, 3.5, 1.0, NAN), (65535.0, 0.0, 0.0, 0.0)),
    (17, (2.75, -3.5, -45.75, NAN), (0.0, 0.0, -45.0, 0.0)),  # |p3| as uint16, sign kept
    (17, (0.0, 0.0, 300.5, 12.0), (0.0, 0.0, 300.0, 0.0)),
    (18, (0.3, -3.5, -300.7, 0.5), (0.296875, 0.0, -300.0, 1.0)),  # 76/256 turns; radius 30 x 10 m
    (18, (2.75, 0.0, 45.75, -1.0), (2.0, 0.0, 45.0, 0.0)),
    (19, (30.75, -3.5, -5.5, 2.0), (30.0, 0.0, -1.0, 1.0)),  # p3 -> -1/+1, p4 > 0
    (19, (10.25, 0.0, 0.0, -2.0), (10.0, 0.0, 1.0, 0.0)),
    (21, (12.75, -3.5, -45.75, NAN), (12.0, 0.0, 0.0, 1.0)),  # NaN yaw reads back +1
    (21, (0.0, 0.0, 0.0, -30.25), (0.0, 0.0, 0.0, -1.0)),
    (21, (0.0, 0.0, 0.0, -1e-8), (0.0, 0.0, 0.0, 1.0)),        # is_negative: <= -FLT_EPSILON only
    (22, (15.75, -3.5, -45.75, NAN), (15.0, 0.0, 0.0, 0.0)),
    (31, (1.0, -25.75, 3.5, 0.25), (0.0, -25.0, 0.0, 1.0)),
    (84, (1.5, 2.5, 3.5, NAN), (0.0, 0.0, 0.0, 0.0)),
    (85, (2.75, 1.0, NAN, NAN), (2.0, 0.0, 0.0, 0.0)),
    (179, (1.75, -3.5, 4.5, 5.5), (1.0, 0.0, 0.0, 0.0)),
    (189, S, (0.0, 0.0, 0.0, 0.0)),
    (195, (1.75, 2.5, 3.5, 4.5), (1.0, 0.0, 0.0, 0.0)),
    (201, (3.75, 2.5, 3.5, 4.5), (3.0, 0.0, 0.0, 0.0)),
]
# (command, params sent, x, y, z sent, params back, x, y, z back): no position, frame 0 back
ARDUPILOT_PLAIN = [
    (20, S, 0, 0, 0.0, (0.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
    (93, (12.5, -3.5, 7.75, -59.5), 0, 0, 0.0, (12.5, -3.0, 7.0, -59.0), 0, 0, 0.0),
    (112, S, 0, 0, 0.0, (2.75, 0.0, 0.0, 0.0), 0, 0, 0.0),
    (115, (-45.75, 10.5, -1.5, 1.75), 0, 0, 0.0, (-45.75, 10.5, -1.0, 1.0), 0, 0, 0.0),
    (177, (3.75, -1.5, 7.25, 8.5), 0, 0, 0.0, (3.0, -1.0, 0.0, 0.0), 0, 0, 0.0),
    (177, (2.0, 40000.0, 0.0, 0.0), 0, 0, 0.0, (2.0, 32767.0, 0.0, 0.0), 0, 0, 0.0),
    (178, (1.75, 4.25, -1.5, 9.5), 0, 0, 0.0, (1.0, 4.25, -1.5, 0.0), 0, 0, 0.0),
    (183, (9.75, 1500.5, 3.0, 4.0), 0, 0, 0.0, (9.0, 1500.0, 0.0, 0.0), 0, 0, 0.0),
    (193, (1.75, -3.5, 0.0, 0.0), 0, 0, 0.0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
    (197, S, 0, 0, 0.0, (2.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
    (203, (1.75, 2.5, -1.5, 1.25), 1, 300, 3.5, (1.0, 2.0, -1.0, 1.0), 1, 44, 0.0),  # uint8/int8; y mod 256
    (205, (-45.75, 0.5, 90.25, 7.5), 0, 0, 0.0, (-45.75, 0.5, 90.25, 0.0), 0, 0, 2.0),  # z back as 2
    (206, (25.5, 3.0, 1.75, 4.0), 0, 0, 0.0, (25.5, 0.0, 1.0, 0.0), 0, 0, 0.0),
    (207, (1.75, 5.0, 0.0, 0.0), 0, 0, 0.0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
    (1000, (-30.75, -170.5, 5.5, -6.5), 300, 7, 1.75, (-30.0, -170.0, 5.0, -6.0), 44, 0, 1.0),  # int8/int16
    (2000, (1.75, 2.5, 1.5, 7.25), 0, 0, 0.0, (1.0, 2.5, 1.0, 7.0), 0, 0, 0.0),
    (2001, (1.75, 2.5, 0.0, 0.0), 0, 0, 0.0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
    (2500, (1.75, 2.5, 0.0, 0.0), 0, 0, 0.0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
    (2501, (255.75, 2.5, 0.0, 0.0), 0, 0, 0.0, (255.0, 0.0, 0.0, 0.0), 0, 0, 0.0),
]


@pytest.mark.parametrize(("cmd", "sent", "back"), ARDUPILOT_LOCATED)
@pytest.mark.parametrize("frame", [MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_INT])
def test_ardupilot_located_commands(cmd, sent, back, frame) -> None:
    it = _item(cmd, sent, frame=frame)
    assert check_item(it, "ardupilot") is None
    got = stored_item(it, "ardupilot")
    assert _params(got) == tuple(None if math.isnan(v) else v for v in back)
    assert (got.command, got.autocontinue, got.x, got.y) == (cmd, 1, LAT, LON)
    assert got.frame == (3 if frame == 6 else 0)
    assert got.z == 20.369998931884766  # 2037 cm * 0.01f in float32 (one float32 step under 20.37)


@pytest.mark.parametrize(("cmd", "sent", "x", "y", "z", "back", "xb", "yb", "zb"), ARDUPILOT_PLAIN)
def test_ardupilot_commands_without_position(cmd, sent, x, y, z, back, xb, yb, zb) -> None:
    it = _item(cmd, sent, frame=M, x=x, y=y, z=z)
    assert check_item(it, "ardupilot") is None
    got = stored_item(it, "ardupilot")
    assert _params(got) == back
    assert (got.x, got.y, got.z, got.autocontinue) == (xb, yb, zb, 1)
    assert got.frame == MavFrame.GLOBAL  # mission_cmd_to_mavlink_int zero-initialises the packet


def test_arduplane_waypoint_packs_radius_and_pass_by_into_bytes() -> None:
    got = stored_item(_item(16, (5.0, 300.5, 2.75, NAN)), "ardupilot", plane=True)
    assert _params(got) == (0.0, 255.0, 2.0, 0.0)


def test_ardupilot_altitude_is_whole_centimetres_and_frames_lose_int() -> None:
    assert alt_cm(20.379) == 2037  # truncated, as the C conversion does
    assert alt_cm(-3.5) == -350
    assert stored_item(_item(16, (0, 0, 0, 0), z=-3.5), "ardupilot").z == -3.5  # -350 * 0.01f
    assert stored_item(_item(16, (0, 0, 0, 0), frame=MavFrame.GLOBAL_TERRAIN_ALT_INT), "ardupilot").frame == 10
    assert stored_item(_item(179, (1, 0, 0, 0), frame=M), "ardupilot").frame == 0  # absolute location


def test_ardupilot_refuses_what_ap_mission_refuses() -> None:
    assert check_item(_item(16, (0, 0, 0, NAN)), "ardupilot") is None  # waypoint yaw may be NaN
    assert check_item(_item(17, (0, 0, 10, NAN)), "ardupilot") is None  # so may LOITER_UNLIM's
    assert check_item(_item(85, (0, 0, NAN, NAN)), "ardupilot") is None
    assert check_item(_item(16, (NAN, 0, 0, 0)), "ardupilot") == R.MAV_MISSION_INVALID_PARAM1
    assert check_item(_item(1000, (-30, 0, NAN, NAN), frame=M), "ardupilot") == R.MAV_MISSION_INVALID_PARAM3
    assert check_item(_item(178, (1, 5, -1, NAN), frame=M), "ardupilot") == R.MAV_MISSION_INVALID_PARAM4
    assert check_item(_item(16, (0, 0, 0, 0), z=83000.5), "ardupilot") == R.MAV_MISSION_INVALID_PARAM7
    assert check_item(_item(179, (0, 0, 0, 0), frame=M, x=900_000_001), "ardupilot") == R.MAV_MISSION_INVALID_PARAM5_X
    assert check_item(_item(MavCmd.DO_SET_MODE, (1, 4, 0, 0), frame=M), "ardupilot") == R.MAV_MISSION_UNSUPPORTED
    assert check_item(_item(MavCmd.MISSION_START, (0, 0, 0, 0), frame=M), "ardupilot") == R.MAV_MISSION_UNSUPPORTED


G = MavFrame.GLOBAL_RELATIVE_ALT_INT
# (command, params sent, params PX4 gives back; None = NaN; yaw compared to 1e-4)
PX4_POSITIONAL = [
    (16, S, (2.75, -3.5, 0.0, 269.5)),                    # pass radius dropped, yaw wrapped
    (16, (0.0, 2.0, 1.0, NAN), (0.0, 2.0, 0.0, None)),
    (16, (1.5, 0.5, 0.0, 450.25), (1.5, 0.5, 0.0, 90.25)),
    (17, (2.75, -3.5, -45.75, 400.25), (0.0, 0.0, -45.75, 40.25)),
    (19, (30.5, -2.0, -5.5, 0.5), (30.5, 0.0, -5.5, 1.0)),  # force heading and exit xtrack as 0/1
    (19, (30.5, 0.5, 5.5, NAN), (30.5, 1.0, 5.5, 0.0)),
    (21, (12.75, 2.75, -3.5, -30.25), (0.0, 2.0, 0.0, 329.75)),  # abort alt dropped, precision uint16
    (21, (0.0, 0.0, 0.0, NAN), (0.0, 0.0, 0.0, None)),
    (22, (15.25, 3.5, 4.5, NAN), (0.0, 0.0, 0.0, None)),  # pitch dropped
    (22, (15.25, 3.5, 4.5, -0.5), (0.0, 0.0, 0.0, 359.5)),
    (31, (0.5, -25.75, 3.5, -1.0), (1.0, -25.75, 0.0, 0.0)),
    (84, (1.5, 2.5, 3.5, -10.0), (0.0, 0.0, 0.0, 350.0)),
    (85, (1.5, 2.5, 3.5, 10.5), (0.0, 0.0, 0.0, 10.5)),
    (195, (1.75, 2.5, 3.5, 4.5), (0.0, 0.0, 0.0, 0.0)),   # not in the format switch: params 0
    (201, (3.75, 2.5, 3.5, 4.5), (0.0, 0.0, 0.0, 0.0)),   # ROI mode 3 (location) is not given back
]
PX4_PLAIN = [20, 93, 112, 178, 179, 189, 197, 203, 205, 206, 1000, 2000, 2001, 2500, 2501]


def _approx(back: tuple[float | None, ...]) -> tuple[object, ...]:
    return tuple(None if v is None else pytest.approx(v, abs=1e-4) for v in back)


@pytest.mark.parametrize(("cmd", "sent", "back"), PX4_POSITIONAL)
def test_px4_positional_commands_keep_only_what_mission_item_s_holds(cmd, sent, back) -> None:
    it = _item(cmd, sent, autocontinue=0)
    assert check_item(it, "px4") is None
    got = stored_item(it, "px4")
    assert _params(got) == _approx(back)
    assert (got.x, got.y, got.frame, got.autocontinue) == (LAT, LON, G, 0)
    assert got.z == pytest.approx(20.379, abs=1e-5)  # float32 altitude


@pytest.mark.parametrize("cmd", PX4_PLAIN)
def test_px4_commands_without_position_come_back_as_sent(cmd) -> None:
    it = _item(cmd, (2.75, -3.5, NAN, -90.5), frame=M, x=-7, y=300, z=-1.25)
    assert check_item(it, "px4") is None
    assert stored_item(it, "px4") == it  # params[0..6] kept, float32-exact values


def test_px4_do_jump_keeps_int16_target_and_uint16_count() -> None:
    got = stored_item(_item(177, (3.75, 2.5, -1.5, 7.25), frame=M, x=0, y=0, z=0.0), "px4")
    assert _params(got) == (3.0, 2.0, -1.5, 7.25)
    assert _params(stored_item(_item(177, (-3.75, -1.0, 0, 0), frame=M), "px4"))[:2] == (-3.0, 0.0)


def test_px4_frames_come_back_as_int_frames() -> None:
    assert stored_item(_item(16, S, frame=MavFrame.GLOBAL_RELATIVE_ALT), "px4").frame == 6
    assert stored_item(_item(16, S, frame=MavFrame.GLOBAL), "px4").frame == 5


def test_px4_fence_and_rally_points() -> None:
    f = MissionType.FENCE
    v = stored_item(_item(5001, (3.6, 1.0, 2.0, 3.0), frame=G, mission_type=f), "px4")
    assert _params(v) == (4.0, 0.0, 0.0, 0.0) and v.frame == MavFrame.GLOBAL_INT  # uint16(p1 + 0.5f)
    c = stored_item(_item(5003, (25.5, 1.0, 0, 0), frame=MavFrame.GLOBAL_INT, mission_type=f), "px4")
    assert _params(c) == (25.5, 0.0, 0.0, 0.0)
    r = stored_item(_item(5100, (1.0, 2.0, 0, 0), mission_type=MissionType.RALLY), "px4")
    assert _params(r) == (0.0, 0.0, 0.0, 0.0) and r.frame == G


def test_px4_refuses_what_parse_mavlink_mission_item_refuses() -> None:
    for cmd in (MavCmd.NAV_LOITER_TURNS, MavCmd.CONDITION_YAW, MavCmd.DO_SET_SERVO, MavCmd.DO_PAUSE_CONTINUE,
                MavCmd.DO_FENCE_ENABLE, MavCmd.DO_SET_MODE):
        frame = G if cmd == MavCmd.NAV_LOITER_TURNS else M
        assert check_item(_item(cmd, (1, 0, 0, 0), frame=frame), "px4") == R.MAV_MISSION_UNSUPPORTED, cmd
    assert check_item(_item(16, S, frame=M), "px4") == R.MAV_MISSION_UNSUPPORTED  # positional in MISSION frame
    assert check_item(_item(178, S, frame=G), "px4") == R.MAV_MISSION_UNSUPPORTED  # DO command with a position
    assert check_item(_item(16, S, frame=MavFrame.GLOBAL_TERRAIN_ALT_INT), "px4") == R.MAV_MISSION_UNSUPPORTED_FRAME
    assert check_item(_item(201, (1.0, 0, 0, 0)), "px4") == R.MAV_MISSION_INVALID_PARAM1  # WPNEXT needs MISSION
    assert check_item(_item(201, (3.0, 0, 0, 0), frame=M), "px4") == R.MAV_MISSION_INVALID_PARAM1
    assert check_item(_item(201, (2.5, 0, 0, 0), frame=M), "px4") is None
    assert check_item(_item(16, (NAN, NAN, NAN, NAN)), "px4") is None  # no NaN check on PX4


def test_dropped_fields_name_what_a_copter_cannot_keep() -> None:
    items = (_item(16, (0, 0, 0, 0)), _item(16, (5.0, 3.75, 0, NAN)), _item(21, (0, 0, 0, NAN)))
    items = tuple(MissionItem(**{**it.wire_fields(), "seq": i}) for i, it in enumerate(items))
    found = dropped_fields(items, "ardupilot")
    assert [(d.seq, d.command, d.field, d.value) for d in found] == [(1, 16, "param2", 3.75)]
    assert dropped_fields(items, "px4") == []
    clean = without_dropped(items[1], "ardupilot")
    assert (clean.param1, clean.param2) == (5.0, 0.0) and math.isnan(clean.param4)
