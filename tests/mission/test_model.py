"""The mission model: enum values against pymavlink's, degE7 rounding, NaN-aware equality."""

from __future__ import annotations

import math

import pytest

from mavsurv.mission.items import MavCmd, MavFrame, MavMissionResult, MissionItem, MissionType, deg_to_e7, e7_to_deg


def test_enum_values_match_pymavlink():
    from mavsurv.wire.dialect import mavlink

    for cmd in MavCmd:
        assert getattr(mavlink, f"MAV_CMD_{cmd.name}") == cmd.value, cmd
    for frame in MavFrame:
        assert getattr(mavlink, f"MAV_FRAME_{frame.name}") == frame.value, frame
    for mtype in MissionType:
        assert getattr(mavlink, f"MAV_MISSION_TYPE_{mtype.name}") == mtype.value, mtype
    for res in MavMissionResult:
        assert getattr(mavlink, res.name) == res.value, res


def test_deg_to_e7_rounds_and_round_trips():
    assert deg_to_e7(47.39774189999) == 473977419  # int() would truncate to ...418
    assert deg_to_e7(-43.17289655) == -431728966
    for x in (0, 1, -1, 473977419, -1799999999, 1800000000, -900000000, 85455941):
        assert deg_to_e7(e7_to_deg(x)) == x
    with pytest.raises(ValueError):
        deg_to_e7(math.nan)


def test_nan_params_compare_equal_and_hash_alike():
    a = MissionItem(seq=3, param4=float("nan"), z=30.0)
    b = MissionItem(seq=3, param4=float("nan"), z=30.0)
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != MissionItem(seq=3, param4=0.0, z=30.0)
    assert isinstance(a.frame, int) and type(a.frame) is int  # plain ints, not enum members


@pytest.mark.parametrize(
    "kw",
    [
        {"x": 900_000_001, "y": 0},
        {"x": 1, "y": -1_800_000_001},
        {"x": 1.5},
        {"param1": "1"},
        {"current": 3},
        {"mission_type": 7},
    ],
)
def test_bad_items_are_refused(kw):
    with pytest.raises(ValueError, match="not understood"):
        MissionItem(seq=0, **kw)
