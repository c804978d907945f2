"""The mission-protocol state machine, driven directly with a fake clock (no sockets)."""

from __future__ import annotations

import math
from dataclasses import asdict

import pytest

from mavsurv.emulator.protocol import Ack, Changed, Count, Item, MissionServer, Note, Request, item_from_fields
from mavsurv.mission.items import MavCmd, MavFrame, MavMissionResult, MissionItem, deg_to_e7

R = MavMissionResult
GCS = ("gcs", 255, 190)
OTHER = ("other", 254, 190)


def wp(seq: int, **kw: object) -> dict:
    it = MissionItem(seq=seq, x=deg_to_e7(47.0 + seq * 1e-4), y=deg_to_e7(8.0), z=20.0, param4=math.nan)
    d = asdict(it)
    d.update(kw)
    return d


def kinds(replies: list) -> list[str]:
    return [type(r).__name__ for r in replies]


def upload(server: MissionServer, items: list[dict], t: float = 0.0, peer=GCS, mission_type: int = 0) -> list:
    out = server.on_count(peer, len(items), mission_type, t)
    for it in items:
        out = server.on_item(peer, it, mission_type, t)
    return out


def test_upload_requests_each_item_in_order_then_accepts():
    s = MissionServer()
    out = s.on_count(GCS, 3, 0, 0.0)
    assert out == [Request(GCS, 0, 0, False)]
    assert s.on_item(GCS, wp(0), 0, 0.01) == [Request(GCS, 1, 0, False)]
    assert s.on_item(GCS, wp(1), 0, 0.02) == [Request(GCS, 2, 0, False)]
    out = s.on_item(GCS, wp(2), 0, 0.03)
    assert out[0] == Ack(GCS, R.MAV_MISSION_ACCEPTED, 0)
    assert Changed(0) in out
    assert [it.seq for it in s.plan(0)] == [0, 1, 2]
    assert s.plan(0)[1].x == wp(1)["x"]


def test_legacy_requests_option_uses_mission_request():
    s = MissionServer(legacy_requests=True)
    assert s.on_count(GCS, 2, 0, 0.0) == [Request(GCS, 0, 0, True)]


def test_out_of_order_item_is_dropped_and_expected_one_rerequested():
    s = MissionServer()
    s.on_count(GCS, 3, 0, 0.0)
    s.on_item(GCS, wp(0), 0, 0.0)
    assert s.on_item(GCS, wp(2), 0, 0.01) == [Request(GCS, 1, 0, False)]
    assert s.on_item(GCS, wp(0), 0, 0.02) == []  # duplicate of one we have: ignored
    s.on_item(GCS, wp(1), 0, 0.03)
    out = s.on_item(GCS, wp(2), 0, 0.04)
    assert out[0] == Ack(GCS, R.MAV_MISSION_ACCEPTED, 0)


def test_missing_item_is_rerequested_every_250ms_five_times_then_cancelled_keeping_old_plan():
    s = MissionServer()
    upload(s, [wp(0), wp(1)])
    old = s.plan(0)
    s.on_count(GCS, 3, 0, 10.0)
    assert s.tick(10.2) == []  # not yet 250 ms
    requests = []
    t = 10.0
    for _ in range(5):
        t += 0.25
        out = s.tick(t)
        assert out == [Request(GCS, 0, 0, False)]
        requests.append(out)
    t += 0.25
    out = s.tick(t)
    assert out[0] == Ack(GCS, R.MAV_MISSION_OPERATION_CANCELLED, 0)
    assert len(requests) == 5
    assert s.plan(0) == old and not s.uploading


@pytest.mark.parametrize(
    ("fields", "result"),
    [
        ({"command": 12345}, R.MAV_MISSION_UNSUPPORTED),
        ({"frame": int(MavFrame.LOCAL_NED)}, R.MAV_MISSION_UNSUPPORTED_FRAME),
        ({"frame": 99}, R.MAV_MISSION_UNSUPPORTED_FRAME),
        ({"x": 950_000_000}, R.MAV_MISSION_INVALID_PARAM5_X),
        ({"y": -1_900_000_000}, R.MAV_MISSION_INVALID_PARAM6_Y),
        ({"z": math.nan}, R.MAV_MISSION_INVALID_PARAM7),
        ({"x": math.nan}, R.MAV_MISSION_INVALID_PARAM5_X),
    ],
)
def test_a_bad_item_nacks_and_keeps_the_previous_mission(fields, result):
    s = MissionServer()
    upload(s, [wp(0), wp(1)])
    old = s.plan(0)
    s.on_count(GCS, 3, 0, 1.0)
    s.on_item(GCS, wp(0), 0, 1.0)
    out = s.on_item(GCS, wp(1, **fields), 0, 1.0)
    assert out[0] == Ack(GCS, result, 0)
    assert s.plan(0) == old
    assert not s.uploading


def test_seq_beyond_count_is_invalid_sequence():
    s = MissionServer()
    s.on_count(GCS, 2, 0, 0.0)
    out = s.on_item(GCS, wp(7), 0, 0.0)
    assert out[0] == Ack(GCS, R.MAV_MISSION_INVALID_SEQUENCE, 0)


def test_counts_beyond_capacity_get_no_space_and_65535_is_invalid():
    s = MissionServer(capacity=10)
    assert s.on_count(GCS, 11, 0, 0.0)[0] == Ack(GCS, R.MAV_MISSION_NO_SPACE, 0)
    assert s.on_count(GCS, 65535, 0, 0.0)[0] == Ack(GCS, R.MAV_MISSION_INVALID, 0)
    assert s.on_count(GCS, 10, 0, 0.0) == [Request(GCS, 0, 0, False)]


def test_second_uploader_is_denied_while_the_first_runs():
    s = MissionServer()
    s.on_count(GCS, 2, 0, 0.0)
    assert s.on_count(OTHER, 2, 0, 0.0)[0] == Ack(OTHER, R.MAV_MISSION_DENIED, 0)
    assert s.on_item(OTHER, wp(0), 0, 0.0) == []
    s.on_item(GCS, wp(0), 0, 0.0)
    assert s.on_item(GCS, wp(1), 0, 0.0)[0] == Ack(GCS, R.MAV_MISSION_ACCEPTED, 0)


def test_count_zero_clears_and_clear_all_clears_every_type():
    s = MissionServer()
    upload(s, [wp(0)])
    fence = [wp(0, command=int(MavCmd.NAV_FENCE_CIRCLE_INCLUSION), frame=5, param1=100.0, mission_type=1)]
    assert upload(s, fence, mission_type=1)[0] == Ack(GCS, R.MAV_MISSION_ACCEPTED, 1)
    assert len(s.plan(1)) == 1 and s.plan(1)[0].mission_type == 1
    assert s.on_count(GCS, 0, 0, 1.0)[0] == Ack(GCS, R.MAV_MISSION_ACCEPTED, 0)
    assert s.plan(0) == () and len(s.plan(1)) == 1
    out = s.on_clear(GCS, 255)
    assert out[0] == Ack(GCS, R.MAV_MISSION_ACCEPTED, 255)
    assert s.plan(1) == ()


def test_fence_type_rejects_mission_commands_and_mission_type_rejects_fence_commands():
    s = MissionServer()
    s.on_count(GCS, 1, 1, 0.0)
    assert s.on_item(GCS, wp(0), 1, 0.0)[0] == Ack(GCS, R.MAV_MISSION_UNSUPPORTED, 1)
    s.on_count(GCS, 1, 0, 0.0)
    out = s.on_item(GCS, wp(0, command=int(MavCmd.NAV_FENCE_CIRCLE_INCLUSION)), 0, 0.0)
    assert out[0] == Ack(GCS, R.MAV_MISSION_UNSUPPORTED, 0)


def test_download_answers_count_and_items_and_bad_seq():
    s = MissionServer()
    upload(s, [wp(0), wp(1)])
    assert s.on_request_list(GCS, 0) == [Count(GCS, 2, 0)]
    out = s.on_request(GCS, 1, 0)
    assert isinstance(out[0], Item) and out[0].item.seq == 1
    assert s.on_request(GCS, 2, 0) == [Ack(GCS, R.MAV_MISSION_INVALID_SEQUENCE, 0)]
    assert s.on_request(GCS, 0, 7)[0].result == R.MAV_MISSION_UNSUPPORTED


def test_download_of_the_type_being_uploaded_is_denied():
    s = MissionServer()
    s.on_count(GCS, 2, 0, 0.0)
    assert s.on_request_list(OTHER, 0) == [Ack(OTHER, R.MAV_MISSION_DENIED, 0)]
    assert s.on_request_list(OTHER, 1) == [Count(OTHER, 0, 1)]


def test_ardupilot_home_slot_overwrites_seq0_and_is_returned_on_download():
    s = MissionServer(home_slot=True, storage="ardupilot")  # home kept as ArduPilot keeps it (frame 0 stays 0)
    home = MissionItem(seq=0, frame=MavFrame.GLOBAL, x=deg_to_e7(47.5), y=deg_to_e7(8.5), z=488.0)
    s.set_home(home)
    assert s.plan(0) == (home,)  # empty ArduPilot mission: just home
    upload(s, [wp(0, command=22, z=5.0), wp(1), wp(2)])
    plan = s.plan(0)
    assert plan[0] == home
    assert [it.seq for it in plan] == [0, 1, 2]
    assert s.on_request_list(GCS, 0) == [Count(GCS, 3, 0)]


def test_home_slot_seq0_is_not_validated():
    s = MissionServer(home_slot=True)
    out = upload(s, [wp(0, command=0, frame=0), wp(1)])
    assert out[0] == Ack(GCS, R.MAV_MISSION_ACCEPTED, 0)


def test_lost_final_ack_is_repeated_when_the_last_item_comes_again():
    s = MissionServer()
    upload(s, [wp(0), wp(1)])
    assert s.on_item(GCS, wp(1), 0, 1.0) == [Ack(GCS, R.MAV_MISSION_ACCEPTED, 0)]
    assert s.on_item(OTHER, wp(1), 0, 1.0) == []


def test_ground_station_cancel_ends_the_upload_and_keeps_the_plan():
    s = MissionServer()
    upload(s, [wp(0)])
    old = s.plan(0)
    s.on_count(GCS, 2, 0, 0.0)
    s.on_item(GCS, wp(0), 0, 0.0)
    out = s.on_ack(GCS, int(R.MAV_MISSION_OPERATION_CANCELLED), 0)
    assert kinds(out) == ["Note"]
    assert not s.uploading and s.plan(0) == old
    assert s.tick(10.0) == []


def test_busy_period_answers_no_space():
    s = MissionServer(busy_until_s=5.0)
    assert s.on_count(GCS, 1, 0, 1.0)[0] == Ack(GCS, R.MAV_MISSION_NO_SPACE, 0)
    assert s.on_count(GCS, 1, 0, 5.0) == [Request(GCS, 0, 0, False)]


def test_recount_from_same_peer_restarts_the_upload():
    s = MissionServer()
    s.on_count(GCS, 3, 0, 0.0)
    s.on_item(GCS, wp(0), 0, 0.0)
    assert s.on_count(GCS, 2, 0, 0.1) == [Request(GCS, 0, 0, False)]
    s.on_item(GCS, wp(0), 0, 0.1)
    assert s.on_item(GCS, wp(1), 0, 0.1)[0].result == R.MAV_MISSION_ACCEPTED
    assert len(s.plan(0)) == 2


def test_item_from_fields_keeps_nan_params_and_scaled_int_in_plain_frame():
    got = item_from_fields(wp(0, frame=3, param4=math.nan), 0)
    assert isinstance(got, MissionItem)
    assert got.frame == 3 and math.isnan(got.param4) and got.x == wp(0)["x"]
    # A non-positional command in the MISSION frame is fine.
    got = item_from_fields(wp(0, frame=2, command=int(MavCmd.NAV_RETURN_TO_LAUNCH), x=0, y=0), 0)
    assert isinstance(got, MissionItem)


def test_notes_are_notes():
    s = MissionServer(capacity=1)
    out = s.on_count(GCS, 2, 0, 0.0)
    assert any(isinstance(r, Note) for r in out)


@pytest.mark.parametrize("seed", range(5))
def test_random_event_storms_keep_the_plan_either_old_or_complete(seed):
    """Seeded random interleavings of counts, items, requests, acks, clears and ticks from three peers."""
    import numpy as np

    rng = np.random.default_rng(seed)
    peers = [GCS, OTHER, ("third", 9, 1)]
    s = MissionServer(capacity=8, home_slot=bool(seed % 2))
    t = 0.0
    last_plan = s.plan(0)
    stored_nonempty = 0
    for _ in range(4000):
        t += float(rng.exponential(0.05))
        peer = peers[int(rng.integers(3))]
        mt = int(rng.choice([0, 0, 0, 1, 7]))
        k = int(rng.integers(8))
        n = int(rng.choice([0, 1, 3, 8, 9, 65535]))
        seq = int(rng.integers(-1, 10)) % 65536
        if k == 0:
            out = s.on_count(peer, n, mt, t)
        elif k in (1, 2, 3):
            bad = rng.random() < 0.1
            out = s.on_item(peer, wp(seq, command=9999 if bad else 16, mission_type=mt), mt, t)
        elif k == 4:
            out = s.on_request(peer, seq, mt)
        elif k == 5:
            out = s.on_request_list(peer, mt)
        elif k == 6:
            out = s.on_ack(peer, int(rng.integers(16)), mt)
        else:
            out = s.tick(t) if rng.random() < 0.9 else s.on_clear(peer, int(rng.choice([0, 1, 255])))
        for r in out:
            assert isinstance(r, (Ack, Request, Count, Item, Note, Changed))
            if isinstance(r, Changed) and r.mission_type == 0:
                last_plan = s.plan(0)
                stored_nonempty += bool(s._plans[0])
        plan = s.plan(0)
        # The plan changes only together with a Changed reply (a whole, accepted upload or a clear).
        assert plan == last_plan
        assert [it.seq for it in plan] == list(range(len(plan)))
        assert all(it.mission_type == 0 for it in plan)
        assert len(plan) <= 8
    assert stored_nonempty > 0  # the storm did complete some uploads
