"""Heartbeat loss on a fleet link: the pure rule, and a real emulator that goes away."""

from __future__ import annotations

import queue

import pytest

from mavsurv.emulator import Emulator
from mavsurv.link.address import parse_url
from mavsurv.link.heartbeat_watch import HeartbeatTracker, HeartbeatWatch


def test_tracker_reports_each_loss_once_and_a_return() -> None:
    tr = HeartbeatTracker(3.0, expected=[1, 2], started_s=0.0)
    tr.note(1, 1.0)
    assert tr.newly_lost(2.9) == []
    assert tr.newly_lost(3.5) == [(2, 3.5)]  # never heard: counted from the start
    assert tr.newly_lost(3.6) == []  # reported once
    assert tr.newly_lost(4.5) == [(1, 3.5)]
    assert tr.lost == {1, 2}
    assert tr.note(1, 5.0) is True  # back
    assert tr.lost == {2}
    assert tr.newly_lost(7.0) == []
    assert tr.newly_lost(8.5) == [(1, 3.5)]  # a new silence is a new loss
    assert tr.note(3, 9.0) is False and tr.heard == {1, 2, 3}
    with pytest.raises(ValueError, match="timeout_s"):
        HeartbeatTracker(0.0)


def test_watch_sees_a_vehicle_fall_silent_and_one_never_heard() -> None:
    lost: queue.Queue[tuple[int, float]] = queue.Queue()
    heard: list[int] = []
    with Emulator(sysid=3, speedup=1.0) as emu:
        watch = HeartbeatWatch(parse_url(f"udpout:{emu.address}"), lambda s, t: lost.put((s, t)),
                               timeout_s=1.5, expected=[3, 4], on_back=heard.append).start()
        try:
            first = lost.get(timeout=60.0)
            assert first[0] == 4 and first[1] > 1.5  # sysid 4 is never on the link
            assert 3 in watch.tracker.heard
            assert 3 not in watch.tracker.lost
            emu.stop()
            second = lost.get(timeout=60.0)
            assert second[0] == 3 and second[1] > 1.5
        finally:
            watch.close()
    assert heard == []
