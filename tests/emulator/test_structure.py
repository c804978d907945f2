"""The emulator's boundaries: what it imports, and the pure parts without pymavlink; the stream scheduler
and when the loop wakes."""

from __future__ import annotations

import ast
import math
import subprocess
import sys
import time
from pathlib import Path

import mavsurv.emulator
from mavsurv.emulator import Emulator
from mavsurv.emulator.dynamics import Geo
from mavsurv.emulator.navigator import Navigator
from mavsurv.emulator.telemetry import (
    HEARTBEAT_REAL_S,
    MAX_REAL_HZ,
    POSITION_MAX_REAL_HZ,
    Telemetry,
)

PKG = Path(mavsurv.emulator.__file__).parent
ALLOWED_MAVSURV = {"mavsurv.mission.items", "mavsurv.mission.storage", "mavsurv.mission", "mavsurv.wire.dialect",
                   "mavsurv.wire.signing", "mavsurv.errors", "mavsurv.atomic"}
PURE = ("dynamics", "protocol", "modes", "navigator", "execution", "commands", "params", "faults", "radio", "fault_modes")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_the_emulator_imports_nothing_of_the_planner():
    for path in PKG.glob("*.py"):
        for name in _imports(path):
            if name.startswith("mavsurv"):
                assert name.startswith("mavsurv.emulator") or name in ALLOWED_MAVSURV, (path.name, name)


def test_pure_modules_run_without_pymavlink():
    code = (
        "import sys\n"
        f"for m in {PURE!r}:\n"
        "    __import__('mavsurv.emulator.' + m)\n"
        "assert 'pymavlink' not in sys.modules, 'pymavlink imported'\n"
        "assert not {'mavsurv.planning.mdp', 'mavsurv.planning.planner', 'mavsurv.planning.learners'} & set(sys.modules)\n"
    )
    # Import the pure modules by file so the package __init__ (which pulls in vehicle.py) stays out.
    loader = (
        "import importlib.util, sys, types\n"
        f"pkg = types.ModuleType('mavsurv.emulator'); pkg.__path__ = [{str(PKG)!r}]\n"
        "sys.modules['mavsurv.emulator'] = pkg\n"
    )
    subprocess.run([sys.executable, "-c", loader + code], check=True)


def test_stream_scheduler_keeps_heartbeat_real_time_and_caps_other_rates():
    nav = Navigator(flavour="px4", geo=Geo(lat_deg=47.0, lon_deg=8.0))
    for speedup, att_real_s in ((1.0, 0.5), (100.0, 1 / MAX_REAL_HZ[30])):
        tel = Telemetry(nav, speedup)
        due: dict[int, list[float]] = {}
        t = 0.0
        while t < 10.0:
            for mid in tel.due(t):
                due.setdefault(mid, []).append(t)
            t = round(t + 0.001, 6)
        hb = due[0]
        assert all(abs((b - a) - HEARTBEAT_REAL_S) < 0.0015 for a, b in zip(hb, hb[1:], strict=False))
        att = due[30]  # ATTITUDE: 2 Hz simulated, capped in real time
        gaps = [b - a for a, b in zip(att, att[1:], strict=False)]
        assert min(gaps) >= att_real_s - 0.0015 and max(gaps) <= att_real_s + 0.0015
        assert 33 not in due  # GLOBAL_POSITION_INT is sampled in simulated time, never here
    tel = Telemetry(nav, 1.0)
    tel.set_interval(33, -1)
    assert 33 not in tel.due_sim(100.0)
    tel.set_interval(33, 0)
    assert 33 in tel.due_sim(200.0)


def test_position_stream_is_sampled_on_a_simulated_time_grid_and_bounds_the_speedup():
    nav = Navigator(flavour="px4", geo=Geo(lat_deg=47.0, lon_deg=8.0))
    tel = Telemetry(nav, 1000.0)
    assert tel.max_speedup() == POSITION_MAX_REAL_HZ / 5.0
    sent = [k * 0.05 for k in range(1, 401) if 33 in tel.due_sim(k * 0.05)]
    # one at the first step, then every 0.2 s of simulated time since boot, none dropped
    assert sent[0] == 0.05 and len(sent) == 101
    assert all(abs(t - 0.2 * (i + 1)) < 1e-9 for i, t in enumerate(sent[1:]))
    tel.set_interval(33, 1e5)  # a client asks for 10 Hz: same grid, halves the reachable speed-up
    assert tel.max_speedup() == POSITION_MAX_REAL_HZ / 10.0
    later = [k * 0.05 for k in range(401, 441) if 33 in tel.due_sim(k * 0.05)]
    # one at once, then on the 0.1 s grid since boot
    assert later[0] == 20.05 and len(later) == 21
    assert all(abs(t / 0.1 - round(t / 0.1)) < 1e-6 for t in later[1:])


def test_emulator_rejects_bad_arguments_before_binding():
    import pytest

    from mavsurv.emulator import Emulator

    for kw, needle in (
        ({"autopilot": "inav"}, "autopilot"),
        ({"speedup": 0.0}, "speedup"),
        ({"home": (47.0, 8.0)}, "home"),
        ({"home": (95.0, 8.0, 0.0)}, "latitude"),
        ({"loss": 2.0}, "loss"),
        ({"capacity": 0}, "capacity"),
        ({"fault_direction": "sideways"}, "fault_direction"),
        ({"port": 70000}, "port"),
    ):
        with pytest.raises(ValueError, match=needle):
            Emulator(**kw)


def test_an_idle_landed_loop_sleeps_until_the_next_telemetry_deadline_and_wakes_often_when_armed():
    """Landed, disarmed and idle, the loop's next wake-up is the earliest telemetry deadline (a real-time
    stream, or the physics step that takes the next position sample), not a 10 ms poll; armed it polls again."""
    with Emulator(speedup=1.0) as emu:
        emu.wait_until(lambda s: s.sim_time_s > 0.3, timeout_s=20.0)
        with emu._lock:  # (the loop thread holds this lock while it works)
            now = time.monotonic()
            tel = emu.telemetry
            assert emu.idle
            position_s = tel.next_position_real_s(emu.clock.real_s, emu.clock.sim_s, emu.dt_s, emu.clock.steps)
            deadline = min(tel.next_due_s(), position_s)
            assert emu.next_wake_s(now) == deadline
            assert deadline - now > 0.01  # at 1x the next position sample is up to 0.2 s away, the others 1 s
            # streams switched off: only the real-time streams and the 1 s heartbeat remain
            for st in tel.streams.values():
                st.rate_hz = 0.0
            assert tel.next_position_real_s(emu.clock.real_s, emu.clock.sim_s, emu.dt_s, emu.clock.steps) == math.inf
            assert emu.next_wake_s(now) == tel.next_heartbeat_s
            emu.nav.armed = True  # flying: events must go out promptly again
            assert not emu.idle
            assert emu.next_wake_s(now) <= now + 0.01
            emu.nav.armed = False
