"""The emulator stores items as each autopilot does (facts §1.6a ArduPilot, §1.6b PX4): rule by rule over MAVLink.

Each command is uploaded with a plain pymavlink ground station and downloaded
again; the read-back must be what a real ArduCopter / PX4 returns (literal
values here, from the facts table, not recomputed by mavsurv.mission.storage).
"""

from __future__ import annotations

import math

import pytest

from mavsurv.emulator.protocol import MISSION_COMMANDS
from mavsurv.mission.items import MavFrame, MissionItem, deg_to_e7

NAN = math.nan
LAT, LON = deg_to_e7(47.3979), deg_to_e7(8.5461)

# command, params sent, frame sent, z sent, params read back from ArduCopter, frame read back, z read back
CASES = [
    (16, (3.75, 2.5, 1.0, NAN), 6, 20.379, (3.0, 0.0, 0.0, 0.0), 3, 20.37),
    (21, (12.9, 1.0, 2.0, NAN), 6, 0.0, (12.0, 0.0, 0.0, 1.0), 3, 0.0),
    (21, (0.0, 0.0, 0.0, -30.0), 5, 488.5, (0.0, 0.0, 0.0, -1.0), 0, 488.5),
    (22, (15.6, 3.0, 4.0, NAN), 6, 15.0, (15.0, 0.0, 0.0, 0.0), 3, 15.0),
    (20, (1.0, 2.0, 3.0, 4.0), 2, 0.0, (0.0, 0.0, 0.0, 0.0), 2, 0.0),
    (19, (30.5, 0.0, -5.0, 2.0), 6, 30.0, (30.0, 0.0, -1.0, 1.0), 3, 30.0),
    (177, (3.0, -1.0, 7.0, 8.0), 2, 0.0, (3.0, -1.0, 0.0, 0.0), 2, 0.0),
    (178, (1.0, 4.25, -1.0, 9.0), 2, 0.0, (1.0, 4.25, -1.0, 0.0), 2, 0.0),
    (195, (1.0, 2.0, 3.0, 4.0), 6, 10.0, (1.0, 0.0, 0.0, 0.0), 3, 10.0),
    (197, (1.0, 2.0, 3.0, 4.0), 2, 0.0, (1.0, 0.0, 0.0, 0.0), 2, 0.0),
    (203, (1.0, 2.0, 3.0, 4.0), 2, 0.0, (1.0, 2.0, 3.0, 4.0), 2, 0.0),
    (205, (-45.0, 0.0, 90.0, 7.0), 2, 0.0, (-45.0, 0.0, 90.0, 0.0), 2, 0.0),
    (207, (1.0, 5.0, 0.0, 0.0), 2, 0.0, (1.0, 0.0, 0.0, 0.0), 2, 0.0),
    (1000, (-30.0, 10.0, 5.0, 6.0), 2, 0.0, (-30.0, 10.0, 5.0, 6.0), 2, 0.0),
    (2000, (0.0, 0.0, 1.0, 0.0), 2, 0.0, (0.0, 0.0, 1.0, 0.0), 2, 0.0),
]
ACCEPTED = [c for c in CASES if c[0] in MISSION_COMMANDS]  # payload commands arrive with the payload work


def _sent(seq: int, case: tuple) -> MissionItem:
    cmd, p, frame, z = case[:4]
    located = frame != MavFrame.MISSION
    return MissionItem(seq=seq, command=cmd, frame=frame, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                       x=LAT if located else 0, y=LON if located else 0, z=z, autocontinue=0)


def _params(it: MissionItem) -> tuple[float | None, ...]:
    return tuple(None if math.isnan(v) else round(v, 5) for v in (it.param1, it.param2, it.param3, it.param4))


def test_ardupilot_flavour_returns_what_arducopter_returns(emulator, gcs) -> None:
    emu = emulator(autopilot="ardupilot", speedup=1)
    g = gcs(emu.address)
    home = MissionItem(seq=0, frame=MavFrame.GLOBAL, x=LAT, y=LON, z=5.0)
    items = [home] + [_sent(i + 1, c) for i, c in enumerate(ACCEPTED)]
    assert g.upload(items) == 0
    back = g.download()
    assert len(back) == len(items)
    assert back[0].z == 488.0  # seq 0 is the vehicle's own home
    for case, got in zip(ACCEPTED, back[1:], strict=True):
        cmd, _p, _frame, _z, params, frame, z = case
        where = f"command {cmd}"
        assert got.command == cmd, where
        assert _params(got) == params, where
        assert got.autocontinue == 1, where
        assert got.frame == frame, where
        assert got.z == pytest.approx(z, abs=1e-4), where
        assert (got.x, got.y) == ((LAT, LON) if frame != MavFrame.MISSION else (0, 0)), where


def test_px4_flavour_returns_what_was_sent(emulator, gcs) -> None:
    emu = emulator(autopilot="px4", speedup=1)
    g = gcs(emu.address)
    items = [_sent(i, c) for i, c in enumerate(ACCEPTED)]
    assert g.upload(items) == 0
    back = g.download()
    assert len(back) == len(items)  # no home item in PX4's list
    for sent, got in zip(items, back, strict=True):
        where = f"command {sent.command}"
        assert (got.command, got.frame, got.x, got.y, got.autocontinue) == (
            sent.command, sent.frame, sent.x, sent.y, sent.autocontinue), where
        assert _params(got) == _params(sent), where
        assert got.z == pytest.approx(sent.z, abs=1e-4), where


def test_ardupilot_flavour_refuses_nan_where_arducopter_does(emulator, gcs) -> None:
    emu = emulator(autopilot="ardupilot", speedup=1)
    g = gcs(emu.address)
    home = MissionItem(seq=0, frame=MavFrame.GLOBAL, x=LAT, y=LON, z=5.0)
    speed = MissionItem(seq=1, command=178, frame=MavFrame.MISSION, param1=1.0, param2=5.0, param3=NAN)
    assert g.upload([home, speed]) == 8  # MAV_MISSION_INVALID_PARAM3 (AP_Mission::sanity_check_params)
