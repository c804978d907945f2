"""Fault injection: the fault line itself, and uploads that survive loss, duplication and reordering."""

from __future__ import annotations

import time

import numpy as np
import pytest

from mavsurv.emulator.faults import FaultLine

pytestmark = pytest.mark.timeout(120)


def run_line(seed: int, n: int = 2000, **kw: float) -> list[bytes]:
    line = FaultLine(rng=np.random.default_rng(seed), **kw)
    for i in range(n):
        line.push(i.to_bytes(4, "little"), "peer", i * 0.001)
    return [d for d, _ in line.pop_ready(1e9)]


def test_fault_line_rates_match_the_probabilities_and_are_seeded():
    out = run_line(1, loss=0.2)
    assert 0.15 < 1 - len(out) / 2000 < 0.25
    assert run_line(1, loss=0.2) == out and run_line(2, loss=0.2) != out
    dup = run_line(1, duplicate=0.1)
    assert 2150 < len(dup) < 2250
    reo = run_line(1, reorder=0.2)
    order = [int.from_bytes(d, "little") for d in reo]
    assert sorted(order) == list(range(2000)) and order != list(range(2000))


def test_fault_line_delay_holds_datagrams_until_due():
    line = FaultLine(delay_s=0.1)
    line.push(b"x", "p", 1.0)
    assert line.pop_ready(1.05) == []
    assert line.next_release_s() == pytest.approx(1.1)
    assert line.pop_ready(1.1) == [(b"x", "p")]
    with pytest.raises(ValueError, match="loss"):
        FaultLine(loss=1.5)


@pytest.mark.parametrize(
    ("faults", "seed"),
    [
        ({"loss": 0.15}, 0),
        ({"loss": 0.2}, 1),
        ({"duplicate": 0.3}, 2),
        ({"reorder": 0.3}, 3),
        ({"loss": 0.1, "duplicate": 0.1, "reorder": 0.1, "delay_s": 0.02}, 4),
    ],
)
def test_upload_survives_faults_with_a_retrying_client(emulator, gcs, square, same, faults, seed):
    emu = emulator(speedup=10, seed=seed, **faults)
    g = gcs(emu.address, timeout_s=10)
    items = square("px4") + square("px4")[1:] + square("px4")[1:]
    items = [it.with_seq(i) for i, it in enumerate(items)]
    result = None
    for _ in range(5):  # a retrying client: a cancelled upload is simply done again
        result = g.upload(items, timeout_s=0.6)
        if result == 0:
            break
    assert result == 0
    stored = emu.mission()
    assert len(stored) == len(items) and all(same(a, b) for a, b in zip(items, stored, strict=True))
    line = emu.faults_in
    touched = (
        line.dropped
        + line.duplicated
        + line.reordered
        + emu.faults_out.dropped
        + emu.faults_out.duplicated
        + emu.faults_out.reordered
    )
    assert touched > 0 or faults.get("delay_s")


def test_a_cancelled_upload_keeps_the_previous_mission(emulator, gcs, square):
    emu = emulator(speedup=10)
    g = gcs(emu.address)
    first = square("px4")
    assert g.upload(first) == 0
    g.drain()
    g.mav.mission_count_send(1, 1, 9, 0)
    assert g.recv("MISSION_REQUEST_INT", timeout_s=1).seq == 0
    g.send_item(first[0])
    # ... and then the ground station goes quiet: the vehicle re-requests, then gives up
    # (PX4 flavour: every 250 ms for 5 s, facts §1.3).
    t0 = time.monotonic()
    ack = g.recv("MISSION_ACK", timeout_s=20)
    assert time.monotonic() - t0 > 4.5  # not before PX4's 5 s (less the first re-request period)
    assert ack.type == 15  # OPERATION_CANCELLED
    assert len(emu.mission()) == len(first)
