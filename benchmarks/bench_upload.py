"""Mission upload throughput: mavsurv's link vs MAVSDK (MissionRaw) vs MAVProxy (``wp load``).

All three upload the same 500-item mission to the same emulator (PX4 flavour, in its
own process, loopback UDP, no injected loss) in the same run.  mavsurv and MAVSDK stay
connected side by side and take turns (``--repeats`` pairs, alternating who goes
first), so load from elsewhere on the machine hits both alike; the report gives the
best and median runs, the median of the per-pair ratios, and each client's CPU time
per item.  Timed: from MISSION_COUNT to the vehicle's final ACK for mavsurv and MAVSDK (``upload(verify=False)`` /
``MissionRaw.upload_mission``); MAVProxy reports its own time from MISSION_COUNT to
the last item sent ("Loaded 500 waypoints in X s"), which excludes the final ACK
and so slightly favours it.

    python benchmarks/bench_upload.py [--items 500] [--repeats 15] [--no-mavproxy]
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mavsurv.emulator import Emulator
from mavsurv.link.vehicle_link import VehicleLink
from mavsurv.mission import formats
from mavsurv.mission.items import MavCmd, Mission, MissionItem, deg_to_e7


def big_mission(n_items: int) -> Mission:
    """A PX4-numbered mission: take-off, then a lawnmower of waypoints, then land."""
    lat0, lon0 = 47.397742, 8.545594
    items = [MissionItem(seq=0, command=MavCmd.NAV_TAKEOFF, x=deg_to_e7(lat0), y=deg_to_e7(lon0), z=30.0,
                         param4=math.nan)]
    for i in range(1, n_items - 1):
        row, col = divmod(i, 25)
        items.append(MissionItem(seq=i, command=MavCmd.NAV_WAYPOINT, param2=2.0, param4=math.nan,
                                 x=deg_to_e7(lat0 + row * 1e-4), y=deg_to_e7(lon0 + col * 1e-4), z=30.0))
    items.append(MissionItem(seq=n_items - 1, command=MavCmd.NAV_LAND, x=deg_to_e7(lat0), y=deg_to_e7(lon0),
                             z=0.0, param4=math.nan))
    return Mission(items=tuple(items), home_lat_deg=lat0, home_lon_deg=lon0, home_alt_m=488.0,
                   autopilot="px4", name="bench")


def _serve(port_q: mp.Queue, stop: mp.Event, capacity: int) -> None:  # type: ignore[type-arg]
    with Emulator(autopilot="px4", capacity=capacity) as emu:
        port_q.put(emu.port)
        stop.wait()


class EmulatorProcess:
    """The emulator in its own process, like a real vehicle: the clients measured here do not
    share a Python interpreter (and its GIL) with the vehicle."""

    def __init__(self, capacity: int) -> None:
        ctx = mp.get_context("spawn")
        self._q: mp.Queue = ctx.Queue()  # type: ignore[type-arg]
        self._stop = ctx.Event()
        self._proc = ctx.Process(target=_serve, args=(self._q, self._stop, capacity), daemon=True)

    def __enter__(self) -> EmulatorProcess:
        self._proc.start()
        self.address = f"127.0.0.1:{self._q.get(timeout=30)}"
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._proc.join(timeout=10)


def run_mavproxy(address: str, wpl_path: Path, timeout_s: float = 120.0) -> tuple[int, float]:
    """MAVProxy's own report (items, seconds) for ``wp load`` of ``wpl_path`` (its home row included).

    MAVProxy is started interactively and the command typed once the vehicle is online:
    a ``--cmd`` given at start-up runs before the first HEARTBEAT and its upload is lost.
    """
    exe = shutil.which("mavproxy.py")
    if exe is None:
        raise RuntimeError("mavproxy.py not found")
    with tempfile.TemporaryDirectory() as state_dir:
        cmd = [sys.executable, exe, f"--master=udpout:{address}", f"--state-basedir={state_dir}"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.PIPE,
                                text=True, cwd=state_dir)
        pattern = re.compile(r"Loaded (\d+) waypoints in ([0-9.]+)s")
        deadline = time.monotonic() + timeout_s
        try:
            assert proc.stdout is not None and proc.stdin is not None
            typed = False
            for line in proc.stdout:
                if not typed and "online system" in line:
                    time.sleep(2.0)  # let MAVProxy finish its start-up requests (params, mode)
                    proc.stdin.write(f"wp load {wpl_path}\n")
                    proc.stdin.flush()
                    typed = True
                m = pattern.search(line)
                if m:
                    return int(m.group(1)), float(m.group(2))
                if time.monotonic() > deadline:
                    break
            raise RuntimeError("MAVProxy did not report the upload")
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _timed(upload) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    cpu0, t0 = time.process_time(), time.perf_counter()
    upload()
    return time.perf_counter() - t0, time.process_time() - cpu0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--items", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=15, help="pairs of mavsurv/MAVSDK uploads")
    ap.add_argument("--mavproxy-repeats", type=int, default=3)
    ap.add_argument("--no-mavproxy", action="store_true")
    args = ap.parse_args()
    from mavsurv.link.mavsdk_backend import MavsdkLink

    mission = big_mission(args.items)
    wall: dict[str, list[float]] = {"mavsurv": [], "mavsdk": [], "mavproxy": []}
    cpu: dict[str, list[float]] = {"mavsurv": [], "mavsdk": []}
    counts = {"mavsurv": args.items, "mavsdk": args.items, "mavproxy": args.items}
    with tempfile.TemporaryDirectory() as tmp, EmulatorProcess(max(1000, args.items)) as emu:
        # Both clients stay connected for the whole run (connection set-up is not timed) and
        # take turns, so load from elsewhere on the machine hits both alike.
        with VehicleLink.connect(f"udpout:{emu.address}", timeout_s=10) as ours, \
                MavsdkLink.connect(f"udpout:{emu.address}", timeout_s=10) as sdk:
            for i in range(args.repeats):
                order = [("mavsurv", ours), ("mavsdk", sdk)]
                for name, link in order if i % 2 == 0 else order[::-1]:
                    w, c = _timed(lambda link=link: link.upload(mission, verify=False))
                    wall[name].append(w)
                    cpu[name].append(c)
            ours.upload(mission, verify=True)  # the last transfer, checked item by item
        if not args.no_mavproxy:
            wpl = Path(tmp) / "bench.waypoints"
            # A .waypoints file carries a home row at seq 0 that MAVProxy uploads too: write
            # one item fewer so that MAVProxy also sends exactly ``--items`` items.
            short = Mission(items=(*mission.items[:-2], mission.items[-1].with_seq(len(mission.items) - 2)),
                            home_lat_deg=mission.home_lat_deg, home_lon_deg=mission.home_lon_deg,
                            home_alt_m=mission.home_alt_m, autopilot="px4", name="bench")
            formats.write(wpl, short)
            for _ in range(args.mavproxy_repeats):
                counts["mavproxy"], seconds = run_mavproxy(emu.address, wpl)
                wall["mavproxy"].append(seconds)
    print(f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
          f"{platform.system()}, {os.cpu_count()} cores")
    print(f"{args.items}-item upload to the PX4-flavour emulator (own process, loopback UDP): "
          f"{args.repeats} alternating mavsurv/MAVSDK pairs, {len(wall['mavproxy'])} MAVProxy runs")
    for k, v in wall.items():
        if not v:
            continue
        best, med = min(v), statistics.median(v)
        extra = f"   client CPU {statistics.median(cpu[k]) / counts[k] * 1e6:5.1f} us/item" if k in cpu else ""
        print(f"  {k:9s} {counts[k]} items  best {best:.3f} s = {counts[k] / best:5.0f} items/s   "
              f"median {med:.3f} s = {counts[k] / med:5.0f} items/s{extra}")
    pair = [s_ / o for o, s_ in zip(wall["mavsurv"], wall["mavsdk"], strict=True)]
    print(f"  mavsurv / mavsdk throughput: median of pairs {statistics.median(pair):.2f}x, "
          f"best {min(wall['mavsdk']) / min(wall['mavsurv']):.2f}x, "
          f"median {statistics.median(wall['mavsdk']) / statistics.median(wall['mavsurv']):.2f}x")
    if wall["mavproxy"]:
        mavproxy_rate = counts["mavproxy"] / statistics.median(wall["mavproxy"])
        r = mavproxy_rate / (args.items / statistics.median(wall["mavsdk"]))
        print(f"  mavproxy / mavsdk throughput: median {r:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
