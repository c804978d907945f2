"""The emulator stores items as each autopilot does, rule by rule over real MAVLink.

Each command is uploaded with a plain pymavlink ground station (MISSION_ITEM_INT) and
downloaded again; the read-back must be what the source-derived rule says (PX4
``mavlink_mission.cpp`` parse/format_mavlink_mission_item; ArduPilot ``AP_Mission.cpp``
mavlink_int_to_mission_cmd/mission_cmd_to_mavlink_int and the ``AP_Mission.h`` struct
types).  The expected values are literals, with fractional, negative and NaN params, not
recomputed by mavsurv.mission.storage.  The emulator takes every command mavsurv emits or
imports except LOITER_TO_ALT (31), the VTOL take-off/land (84, 85) and DO_PAUSE_CONTINUE
(193), which it answers UNSUPPORTED (they are covered in tests/mission/test_storage.py).
"""

from __future__ import annotations

import math

import pytest

from mavsurv.mission.items import MavFrame, MissionItem, deg_to_e7

NAN = math.nan
LAT, LON = deg_to_e7(47.3979), deg_to_e7(8.5461)
G, M = MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.MISSION
S = (2.75, -3.5, -45.75, -90.5)

# command, params sent, frame sent, x, y, z sent, params back, frame back, x, y, z back (None: NaN; yaw to 1e-4)
ARDUCOPTER = [
    (16, S, G, LAT, LON, 20.379, (2.0, 0.0, 0.0, 0.0), 3, LAT, LON, 20.369998931884766),
    (16, (3.75, 2.5, 1.0, NAN), MavFrame.GLOBAL_INT, LAT, LON, 488.5, (3.0, 0.0, 0.0, 0.0), 0, LAT, LON, 488.5),
    (17, (2.75, -3.5, -45.75, NAN), G, LAT, LON, 30.0, (0.0, 0.0, -45.0, 0.0), 3, LAT, LON, 30.0),
    (18, (0.3, -3.5, -300.7, 0.5), G, LAT, LON, 30.0, (0.296875, 0.0, -300.0, 1.0), 3, LAT, LON, 30.0),
    (19, (30.75, -3.5, -5.5, 2.0), G, LAT, LON, 30.0, (30.0, 0.0, -1.0, 1.0), 3, LAT, LON, 30.0),
    (20, S, M, 0, 0, 0.0, (0.0, 0.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (21, (12.75, -3.5, -45.75, NAN), G, LAT, LON, 0.0, (12.0, 0.0, 0.0, 1.0), 3, LAT, LON, 0.0),
    (21, (0.0, 0.0, 0.0, -30.25), G, LAT, LON, 0.0, (0.0, 0.0, 0.0, -1.0), 3, LAT, LON, 0.0),
    (22, (15.75, -3.5, -45.75, NAN), G, LAT, LON, 15.0, (15.0, 0.0, 0.0, 0.0), 3, LAT, LON, 15.0),
    (93, (12.5, -3.5, 7.75, -59.5), M, 0, 0, 0.0, (12.5, -3.0, 7.0, -59.0), 0, 0, 0, 0.0),
    (112, S, M, 0, 0, 0.0, (2.75, 0.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (115, (-45.75, 10.5, -1.5, 1.75), M, 0, 0, 0.0, (-45.75, 10.5, -1.0, 1.0), 0, 0, 0, 0.0),
    (177, (3.75, -1.5, 7.25, 8.5), M, 0, 0, 0.0, (3.0, -1.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (178, (1.75, 4.25, -1.5, 9.5), M, 0, 0, 0.0, (1.0, 4.25, -1.5, 0.0), 0, 0, 0, 0.0),
    (179, (1.75, -3.5, 4.5, 5.5), G, LAT, LON, 10.0, (1.0, 0.0, 0.0, 0.0), 3, LAT, LON, 10.0),
    (183, (9.75, 1500.5, 3.0, 4.0), M, 0, 0, 0.0, (9.0, 1500.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (189, S, G, LAT, LON, 10.0, (0.0, 0.0, 0.0, 0.0), 3, LAT, LON, 10.0),
    (195, (1.75, 2.5, 3.5, 4.5), G, LAT, LON, 10.0, (1.0, 0.0, 0.0, 0.0), 3, LAT, LON, 10.0),
    (197, S, M, 0, 0, 0.0, (2.0, 0.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (201, (3.75, 2.5, 3.5, 4.5), G, LAT, LON, 10.0, (3.0, 0.0, 0.0, 0.0), 3, LAT, LON, 10.0),
    (203, (1.75, 2.5, -1.5, 1.25), M, 1, 300, 3.5, (1.0, 2.0, -1.0, 1.0), 0, 1, 44, 0.0),
    (205, (-45.75, 0.5, 90.25, 7.5), M, 0, 0, 0.0, (-45.75, 0.5, 90.25, 0.0), 0, 0, 0, 2.0),
    (206, (25.5, 3.0, 1.75, 4.0), M, 0, 0, 0.0, (25.5, 0.0, 1.0, 0.0), 0, 0, 0, 0.0),
    (207, (1.75, 5.0, 0.0, 0.0), M, 0, 0, 0.0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (1000, (-30.75, -170.5, 5.5, -6.5), M, 300, 7, 1.75, (-30.0, -170.0, 5.0, -6.0), 0, 44, 0, 1.0),
    (2000, (1.75, 2.5, 1.5, 7.25), M, 0, 0, 0.0, (1.0, 2.5, 1.0, 7.0), 0, 0, 0, 0.0),
    (2001, (1.75, 2.5, 0.0, 0.0), M, 0, 0, 0.0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (2500, (1.75, 2.5, 0.0, 0.0), M, 0, 0, 0.0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0, 0.0),
    (2501, (255.75, 2.5, 0.0, 0.0), M, 0, 0, 0.0, (255.0, 0.0, 0.0, 0.0), 0, 0, 0, 0.0),
]
_PLAIN = (2.75, -3.5, NAN, -90.5)
PX4 = [
    (16, S, G, LAT, LON, 20.25, (2.75, -3.5, 0.0, 269.5), 6, LAT, LON, 20.25),
    (16, (0.0, 2.0, 1.0, NAN), MavFrame.GLOBAL_RELATIVE_ALT, LAT, LON, 20.25, (0.0, 2.0, 0.0, None), 6, LAT, LON,
     20.25),
    (17, (2.75, -3.5, -45.75, 400.25), G, LAT, LON, 30.0, (0.0, 0.0, -45.75, 40.25), 6, LAT, LON, 30.0),
    (19, (30.5, -2.0, -5.5, 0.5), G, LAT, LON, 30.0, (30.5, 0.0, -5.5, 1.0), 6, LAT, LON, 30.0),
    (21, (12.75, 2.75, -3.5, -30.25), MavFrame.GLOBAL_INT, LAT, LON, 488.5, (0.0, 2.0, 0.0, 329.75), 5, LAT, LON,
     488.5),
    (21, (0.0, 0.0, 0.0, NAN), G, LAT, LON, 0.0, (0.0, 0.0, 0.0, None), 6, LAT, LON, 0.0),
    (22, (15.25, 3.5, 4.5, NAN), G, LAT, LON, 15.0, (0.0, 0.0, 0.0, None), 6, LAT, LON, 15.0),
    (22, (15.25, 3.5, 4.5, -0.5), G, LAT, LON, 15.0, (0.0, 0.0, 0.0, 359.5), 6, LAT, LON, 15.0),
    (195, (1.75, 2.5, 3.5, 4.5), G, LAT, LON, 10.0, (0.0, 0.0, 0.0, 0.0), 6, LAT, LON, 10.0),
    (201, (3.75, 2.5, 3.5, 4.5), G, LAT, LON, 10.0, (0.0, 0.0, 0.0, 0.0), 6, LAT, LON, 10.0),
    (177, (3.75, 2.5, -1.5, 7.25), M, 0, 0, 0.0, (3.0, 2.0, -1.5, 7.25), 2, 0, 0, 0.0),
] + [(cmd, _PLAIN, M, -7, 300, -1.25, (2.75, -3.5, None, -90.5), 2, -7, 300, -1.25)
     for cmd in (20, 93, 112, 178, 179, 189, 197, 203, 205, 206, 1000, 2000, 2001, 2500, 2501)]


def _sent(seq: int, case: tuple) -> MissionItem:
    cmd, p, frame, x, y, z = case[:6]
    return MissionItem(seq=seq, command=cmd, frame=frame, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                       x=x, y=y, z=z, autocontinue=0)


def _check(case: tuple, got: MissionItem, *, autocontinue: int) -> None:
    cmd, _p, _f, _x, _y, _z, params, frame, x, y, z = case
    where = f"command {cmd}"
    assert got.command == cmd, where
    assert tuple(None if math.isnan(v) else v for v in (got.param1, got.param2, got.param3, got.param4)) == tuple(
        None if v is None else pytest.approx(v, abs=1e-4) for v in params), where
    assert (got.frame, got.x, got.y, got.autocontinue) == (frame, x, y, autocontinue), where
    assert got.z == pytest.approx(z, abs=1e-9), where  # exact float32 values


def test_ardupilot_flavour_returns_what_ap_mission_gives_back(emulator, gcs) -> None:
    emu = emulator(autopilot="ardupilot", speedup=1)
    g = gcs(emu.address)
    home = MissionItem(seq=0, frame=MavFrame.GLOBAL, x=LAT, y=LON, z=5.0)
    items = [home] + [_sent(i + 1, c) for i, c in enumerate(ARDUCOPTER)]
    assert g.upload(items) == 0
    back = g.download()
    assert len(back) == len(items)
    assert back[0].z == 488.0  # seq 0 is the vehicle's own home
    for case, got in zip(ARDUCOPTER, back[1:], strict=True):
        _check(case, got, autocontinue=1)  # ArduPilot reads every item back with autocontinue 1


def test_px4_flavour_returns_what_format_mavlink_mission_item_gives_back(emulator, gcs) -> None:
    emu = emulator(autopilot="px4", speedup=1)
    g = gcs(emu.address)
    items = [_sent(i, c) for i, c in enumerate(PX4)]
    assert g.upload(items) == 0
    back = g.download()
    assert len(back) == len(items)  # no home item in PX4's list
    for case, got in zip(PX4, back, strict=True):
        _check(case, got, autocontinue=0)  # PX4 keeps autocontinue


@pytest.mark.parametrize(("autopilot", "item", "result"), [
    ("ardupilot", MissionItem(seq=1, command=178, frame=M, param1=1.0, param2=5.0, param3=NAN), 8),  # INVALID_PARAM3
    ("ardupilot", MissionItem(seq=1, command=16, frame=G, x=LAT, y=LON, z=83000.5), 12),  # INVALID_PARAM7
    ("px4", MissionItem(seq=0, command=18, frame=G, x=LAT, y=LON, z=30.0, param1=2.0), 3),  # LOITER_TURNS unsupported
    ("px4", MissionItem(seq=0, command=207, frame=M, param1=1.0), 3),  # DO_FENCE_ENABLE unsupported
    ("px4", MissionItem(seq=0, command=201, frame=G, x=LAT, y=LON, z=5.0, param1=1.0), 6),  # ROI WPNEXT at a place: INVALID_PARAM1
    ("px4", MissionItem(seq=0, command=16, frame=MavFrame.GLOBAL_TERRAIN_ALT_INT, x=LAT, y=LON, z=5.0), 2),
])
def test_each_flavour_refuses_what_its_parser_refuses(emulator, gcs, autopilot, item, result) -> None:
    emu = emulator(autopilot=autopilot, speedup=1)
    g = gcs(emu.address)
    home = [MissionItem(seq=0, frame=MavFrame.GLOBAL, x=LAT, y=LON, z=5.0)] if autopilot == "ardupilot" else []
    assert g.upload([*home, item]) == result
    assert len(emu.mission(0)) == (1 if autopilot == "ardupilot" else 0)  # nothing stored (ArduPilot: its home)
