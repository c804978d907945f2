"""Emulator benchmark: achieved speed-up and CPU use, and 500-item upload rates of three real clients.

    python benchmarks/bench_emulator.py              # full run (figures in docs/performance.md)
    python benchmarks/bench_emulator.py --quick      # shorter windows, 100 items

Speed-up: the emulator flies a long mission (so physics and telemetry are busy)
for a fixed real-time window at each requested speed-up; the figure is simulated
seconds advanced per real second, and CPU is the process CPU time over the
window (the benchmark's main thread only sleeps meanwhile).

Uploads: a 500-item mission (takeoff + waypoints) is uploaded by MAVSDK-Python
(MissionRaw), by a plain pymavlink ground station (request/item loop, no
pipelining) and by MAVProxy (``wp load`` of a WPL file, timed from the command
to its "MISSION_ACK ... ACCEPTED" line).  Items/s = items / wall time.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from mavsurv.emulator import Emulator
from mavsurv.emulator.dynamics import Geo
from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, deg_to_e7

HOME = (47.397742, 8.545594, 488.0)


def mission(n_items: int, autopilot: str = "px4", spacing_m: float = 30.0) -> list[MissionItem]:
    """Takeoff then waypoints on a lawn-mower pattern, wire numbering of ``autopilot``."""
    geo = Geo(lat_deg=HOME[0], lon_deg=HOME[1], alt_m=HOME[2])
    items: list[MissionItem] = []
    if autopilot == "ardupilot":
        items.append(MissionItem(seq=0, frame=MavFrame.GLOBAL, x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=HOME[2]))
    items.append(
        MissionItem(seq=len(items), command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(HOME[0]), y=deg_to_e7(HOME[1]), z=20.0)
    )
    row = 10
    while len(items) < n_items:
        k = len(items)
        r, c = divmod(k, row)
        e = (c if r % 2 == 0 else row - 1 - c) * spacing_m
        lat, lon = geo.to_latlon(e, r * spacing_m)
        items.append(MissionItem(seq=k, x=deg_to_e7(lat), y=deg_to_e7(lon), z=20.0, param4=math.nan))
    return items


# ------------------------------------------------------------------ speed-up
def bench_speedup(speedup: float, window_s: float) -> tuple[float, float]:
    """(achieved sim s per real s, CPU % of one core) while flying a long mission."""
    from mavsurv.wire.dialect import mavutil

    with Emulator(autopilot="px4", speedup=speedup, home=HOME) as emu:
        conn = mavutil.mavlink_connection(f"udpout:{emu.address}", source_system=255)
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        items = mission(200)
        with emu._lock:  # preload the mission (the upload is benchmarked separately)
            emu.server._plans[0] = tuple(items)
            emu.nav.set_mission(tuple(items))
            emu.nav.start_mission(math.nan, math.nan)
        stop = threading.Event()

        def drain() -> None:  # a client that reads all telemetry, like a GCS would
            while not stop.is_set():
                conn.recv_match(blocking=True, timeout=0.1)

        reader = threading.Thread(target=drain, daemon=True)
        reader.start()
        time.sleep(0.2)
        s0, r0, c0 = emu.snapshot().sim_time_s, time.monotonic(), time.process_time()
        time.sleep(window_s)
        s1, r1, c1 = emu.snapshot().sim_time_s, time.monotonic(), time.process_time()
        stop.set()
        reader.join()
        conn.close()
        assert emu.errors == 0
    return (s1 - s0) / (r1 - r0), 100.0 * (c1 - c0) / (r1 - r0)


# ------------------------------------------------------------------- uploads
def upload_pymavlink(address: str, items: list[MissionItem]) -> float:
    from mavsurv.wire.dialect import mavutil

    conn = mavutil.mavlink_connection(f"udpout:{address}", source_system=255, source_component=190)
    conn.mav.heartbeat_send(6, 8, 0, 0, 0)
    conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    t0 = time.perf_counter()
    conn.mav.mission_count_send(1, 1, len(items), 0)
    while True:
        m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=5)
        if m is None:
            raise TimeoutError("pymavlink upload stalled")
        if m.get_type() == "MISSION_ACK":
            if m.type != 0:
                raise RuntimeError(f"NACK {m.type}")
            break
        it = items[m.seq]
        conn.mav.mission_item_int_send(1, 1, **it.wire_fields())
    dt = time.perf_counter() - t0
    conn.close()
    return dt


def upload_mavsdk(address: str, items: list[MissionItem]) -> float:
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionItem as RawItem
    from mavsdk.plugins.mission_raw import MissionRaw

    raw = [
        RawItem(**{**it.wire_fields(), "current": int(i == 0)})
        for i, it in enumerate(items)
    ]
    with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as drone:
        drone.add_any_connection(f"udpout://{address}")
        system = drone.first_autopilot(10.0)
        mr = MissionRaw(system)
        t0 = time.perf_counter()
        mr.upload_mission(raw)
        return time.perf_counter() - t0


def upload_mavproxy(address: str, items: list[MissionItem]) -> float:
    exe = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
    with tempfile.TemporaryDirectory() as tmp:
        wpl = Path(tmp) / "m.waypoints"
        rows = ["QGC WPL 110"]
        for it in items:
            frame = {5: 0, 6: 3}.get(it.frame, it.frame)
            p4 = 0.0 if math.isnan(it.param4) else it.param4
            rows.append(
                "\t".join(
                    str(v)
                    for v in (
                        it.seq,
                        int(it.seq == 0),
                        frame,
                        it.command,
                        it.param1,
                        it.param2,
                        it.param3,
                        p4,
                        f"{it.x / 1e7:.8f}",
                        f"{it.y / 1e7:.8f}",
                        it.z,
                        it.autocontinue,
                    )
                )
            )
        wpl.write_text("\n".join(rows) + "\n")
        proc = subprocess.Popen(
            [sys.executable, exe, f"--master=udpout:{address}", "--no-state", "--nowait", "--default-modules=wp"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=tmp,
            env=dict(os.environ, MAVLINK20="1"),
        )
        lines: queue.Queue[tuple[float, str]] = queue.Queue()

        def read() -> None:
            assert proc.stdout is not None
            for line in proc.stdout:
                lines.put((time.perf_counter(), line))

        threading.Thread(target=read, daemon=True).start()

        def wait_for(text: str, timeout_s: float = 60.0) -> float:
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                try:
                    t, line = lines.get(timeout=0.1)
                except queue.Empty:
                    continue
                if text in line:
                    return t
            raise TimeoutError(f"MAVProxy never printed {text!r}")

        try:
            wait_for("online system 1")
            assert proc.stdin is not None
            t0 = time.perf_counter()
            proc.stdin.write(f"wp load {wpl}\n")
            proc.stdin.flush()
            t1 = wait_for("MISSION_ACK: TYPE_MISSION: ACCEPTED")
        finally:
            proc.kill()
            proc.wait()
        return t1 - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short windows and 100 items")
    ap.add_argument("--items", type=int, default=None, help="items per upload (default 500)")
    ap.add_argument("--repeats", type=int, default=3, help="uploads per client (best and median reported)")
    args = ap.parse_args()
    window = 1.5 if args.quick else 5.0
    n = args.items or (100 if args.quick else 500)
    print(f"# bench_emulator  python {platform.python_version()}  {platform.machine()}  {os.cpu_count()} cores")
    print()
    print("| speedup asked | achieved (sim s / real s) | CPU (% of one core) |")
    print("|---:|---:|---:|")
    for speedup in (1, 10, 100, 300, 1000):
        got, cpu = bench_speedup(speedup, window)
        print(f"| {speedup} | {got:.1f} | {cpu:.0f} |", flush=True)
    print()
    print(f"| client | {n}-item upload, median s | items/s (median) | best s |")
    print("|---|---:|---:|---:|")
    items = mission(n)
    for name, fn in (
        ("MAVSDK-Python 4 (MissionRaw)", upload_mavsdk),
        ("pymavlink (plain loop)", upload_pymavlink),
        ("MAVProxy (wp load)", upload_mavproxy),
    ):
        times = []
        for _ in range(args.repeats):
            with Emulator(autopilot="px4", speedup=1.0, home=HOME) as emu:
                times.append(fn(emu.address, items))
                assert len(emu.mission()) == n
        times.sort()
        med = times[len(times) // 2]
        print(f"| {name} | {med:.3f} | {n / med:.0f} | {times[0]:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
