"""The simulated clock slows instead of thinning position telemetry (a pymavlink client on loopback)."""

from __future__ import annotations

import json
import time

from mavsurv.emulator import Emulator
from mavsurv.emulator.telemetry import POSITION_MAX_REAL_HZ
from mavsurv.wire.dialect import mavutil


def _positions(emu: Emulator, real_s: float, *, at_least: int = 0, timeout_s: float = 30.0) -> list[int]:
    """time_boot_ms of the GLOBAL_POSITION_INT a client receives during ``real_s`` real seconds,
    and on until ``at_least`` have come (a loaded machine runs the clock slower), up to ``timeout_s``.

    (The sample sent at the very first physics step, 50 ms after boot, is left out: the grid starts after it.)
    """
    conn = mavutil.mavlink_connection(f"udpout:{emu.address}", source_system=255)
    try:
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # be heard: telemetry goes to known peers
        out: list[int] = []
        start = time.monotonic()
        end = start + real_s
        while time.monotonic() < end or (len(out) < at_least and time.monotonic() < start + timeout_s):
            msg = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.2)
            if msg is not None and msg.time_boot_ms >= 200:
                out.append(msg.time_boot_ms)
        return out
    finally:
        conn.close()


def test_high_speedup_keeps_every_simulated_position_sample_and_slows_the_clock(tmp_path) -> None:
    log = tmp_path / "events.jsonl"
    ceiling = POSITION_MAX_REAL_HZ / 5.0  # 5 Hz simulated GLOBAL_POSITION_INT
    with Emulator(speedup=1000, port=0, log_path=log) as emu:
        assert emu.effective_speedup == ceiling < 1000
        t0_real, t0_sim = time.monotonic(), emu.snapshot().sim_time_s
        stamps = _positions(emu, 1.0, at_least=300)
        s = emu.snapshot()
        rate = (s.sim_time_s - t0_sim) / (time.monotonic() - t0_real)
    assert s.speedup == ceiling
    assert rate <= ceiling * 1.05  # the clock runs at the effective speed-up, not at 1000x
    # every 200 ms of simulated time, on the grid since boot, none skipped (loopback, no faults);
    # how many arrive per real second depends on the machine, so only a floor on the count
    assert len(stamps) >= 300
    assert all(t % 200 == 0 for t in stamps)
    gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert sum(g != 200 for g in gaps) <= len(gaps) // 100
    start = json.loads(log.read_text().splitlines()[0])
    assert start["event"] == "start" and start["speedup"] == 1000 and start["effective_speedup"] == ceiling


def test_low_speedup_is_not_limited() -> None:
    with Emulator(speedup=50, port=0) as emu:
        assert emu.effective_speedup == 50
        stamps = _positions(emu, 0.5)
        assert emu.snapshot().speedup == 50
    gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert gaps and all(g == 200 for g in gaps)
