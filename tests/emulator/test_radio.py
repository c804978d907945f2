"""Radio link profiles: serialisation at the bandwidth, FIFO jitter, Gilbert–Elliott bursts, presets."""

from __future__ import annotations

import numpy as np
import pytest

from mavsurv.emulator.radio import PRESETS, LinkProfile, RadioLine, profile


def _release_times(line: RadioLine, n: int, size: int, t0: float = 0.0) -> list[float]:
    for i in range(n):
        line.push(bytes([i % 256]) * size, "p", t0)
    out = []
    t = t0
    while line.next_release_s() < float("inf"):
        t = line.next_release_s()
        out += [t] * len(line.pop_ready(t))
    return out


def test_bytes_queue_and_leave_at_the_bandwidth():
    # 100 bytes at 8000 bit/s = 0.1 s each, queued back to back, plus 0.05 s latency.
    line = RadioLine(LinkProfile(bandwidth_bps=8000, latency_s=0.05))
    assert _release_times(line, 3, 100) == pytest.approx([0.15, 0.25, 0.35])
    # 10 bits a byte (UART 8N1): 100 bytes at 57,600 bit/s take 1000/57600 s.
    assert PRESETS["sik-57600"].serialisation_s(100) == pytest.approx(1000 / 57600)


def test_a_full_queue_drops_at_the_tail():
    line = RadioLine(LinkProfile(bandwidth_bps=8000, queue_s=0.25))
    times = _release_times(line, 10, 100)
    assert len(times) == 3 and line.overflowed == 7  # 0.0, 0.1, 0.2 s of backlog fit; the rest is dropped


def test_jitter_keeps_the_order_reordering_breaks_it():
    line = RadioLine(LinkProfile(latency_s=0.01, jitter_s=0.02), np.random.default_rng(3))
    for i in range(500):
        line.push(i.to_bytes(2, "little"), "p", i * 0.001)
    got = [int.from_bytes(d, "little") for d, _ in line.pop_ready(10.0)]
    assert got == list(range(500))
    line = RadioLine(LinkProfile(reorder=0.2), np.random.default_rng(3))
    for i in range(500):
        line.push(i.to_bytes(2, "little"), "p", i * 0.001)
    got = [int.from_bytes(d, "little") for d, _ in line.pop_ready(10.0)]
    assert sorted(got) == list(range(500)) and got != list(range(500)) and line.reordered > 50


def test_burst_loss_has_the_asked_rate_and_mean_burst_duration():
    # A frame every 10 ms, fades of 40 ms on average: runs of about 4 lost frames.
    line = RadioLine(LinkProfile(burst_loss=0.1, burst_s=0.04), np.random.default_rng(7))
    lost = []
    for i in range(100_000):
        before = line.dropped
        line.push(b"x", "p", i * 0.01)
        lost.append(line.dropped > before)
    rate = sum(lost) / len(lost)
    runs, run = [], 0
    for x in lost:
        if x:
            run += 1
        elif run:
            runs.append(run)
            run = 0
    assert rate == pytest.approx(0.1, abs=0.01)
    # Sampled every 10 ms a run ends with probability (1 - 0.1)(1 - exp(-dt (a + b))), a + b = 25 / 0.9 per s.
    assert np.mean(runs) == pytest.approx(1 / (0.9 * (1 - np.exp(-0.01 * 25 / 0.9))), rel=0.08)
    # A direction that sends rarely is not stuck in a fade: one frame a second, independent draws.
    sparse = RadioLine(LinkProfile(burst_loss=0.1, burst_s=0.04), np.random.default_rng(8))
    for i in range(5000):
        sparse.push(b"x", "p", float(i))
    assert sparse.dropped / 5000 == pytest.approx(0.1, abs=0.015)
    # Independent loss at the same rate gives runs of about 1 / (1 - 0.1) = 1.1 frames.
    line = RadioLine(LinkProfile(loss=0.1), np.random.default_rng(7))
    for i in range(20_000):
        line.push(b"x", "p", i * 1e-4)
    assert line.dropped / 20_000 == pytest.approx(0.1, abs=0.01) and line.burst_dropped == 0


def test_same_seed_same_pattern():
    def pattern(seed: int) -> list[bytes]:
        line = RadioLine(PRESETS["lte"].with_(duplicate=0.1, reorder=0.1), np.random.default_rng(seed))
        for i in range(300):
            line.push(i.to_bytes(2, "little"), "p", i * 0.001)
        return [d for d, _ in line.pop_ready(100.0)]

    assert pattern(1) == pattern(1) and pattern(1) != pattern(2)


def test_presets_and_overrides():
    sik = profile("sik-57600", burst_loss=0.1)
    assert (sik.bandwidth_bps, sik.bits_per_byte, sik.burst_loss) == (57_600, 10, 0.1)
    assert profile(None).transparent and not profile("wifi").transparent
    assert profile("lte", loss=None).loss == PRESETS["lte"].loss
    with pytest.raises(ValueError, match="not understood"):
        profile("sik-9600")
    for bad in ({"loss": 1.0}, {"latency_s": -1.0}, {"burst_s": 0.0}, {"bandwidth_bps": float("nan")}):
        with pytest.raises(ValueError, match="not understood"):
            LinkProfile(**bad)
    assert "57600 bit/s" in sik.describe() and "burst loss 10 %" in sik.describe()
