"""The adaptive re-send timer (RFC 6298 estimator, Karn's rule, backoff, fixed give-up), and how a lost
final ACK is shown."""

from __future__ import annotations

import pytest

from mavsurv.link.records import UploadResult
from mavsurv.link.retransmit import MIN_RTO_S, MIN_STALL_STEP_S, Retransmit


def test_timer_follows_the_round_trip_within_the_devguide_bounds():
    rt = Retransmit(retries=5)
    assert rt.rto_s(0.25) == 0.25  # no sample yet: the devguide's timer
    for _ in range(50):
        rt.sample(0.002)
    assert rt.rto_s(0.25) == MIN_RTO_S  # a fast link: the floor, not 250 ms
    assert rt.rto_s(0.25, attempt=1) == 2 * MIN_RTO_S and rt.rto_s(0.25, attempt=10) == 0.25
    slow = Retransmit(retries=5)
    for _ in range(50):
        slow.sample(0.4)
    assert slow.rto_s(0.25) == 0.25 and slow.rto_s(1.5) == pytest.approx(0.4, rel=0.05)
    slow.sample(float("nan"))
    assert slow.srtt_s == pytest.approx(0.4, rel=0.05)


def test_give_up_time_is_fixed_by_the_retry_budget():
    rt = Retransmit(retries=5)
    rt.progress(100.0)
    assert not rt.given_up(100.0 + 6 * MIN_STALL_STEP_S - 0.01, 0.25)
    assert rt.given_up(100.0 + 6 * MIN_STALL_STEP_S, 0.25)
    assert not rt.given_up(108.9, 1.5) and rt.given_up(109.0, 1.5)


def test_a_lost_final_ack_is_shown_beside_a_matching_read_back():
    lost = UploadResult(counts={"mission": 24}, verified=True, acknowledged=False, elapsed_s=1.0)
    assert lost.summary() == "24 mission items, verified (final MISSION_ACK lost; the read-back matches), 1.00 s"
    ok = UploadResult(counts={"mission": 24}, verified=True, acknowledged=True, elapsed_s=1.0)
    assert ok.summary() == "24 mission items, verified, 1.00 s"
