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

With ``--startup`` it measures the whole ``mavsurv upload`` command instead, process
start included, for the 23-item paper mission (``missions/paper-6x6/paper-6x6.plan``,
or ``--grid`` to plan ``missions/paper-6x6.yaml`` in the command): time to the first
MISSION_ITEM_INT the vehicle receives and the total wall time, against the emulator
(PX4 flavour, all parameters) and against one with no parameters at all
(``--params none``), each in its own process; ``benchmarks/mavsdk_upload_once.py``
(plain MAVSDK-Python, no read-back, no pre-flight checks) uploads the same plan to
both in the same run as the anchor.  Clients take turns in a rotating order.

    python benchmarks/bench_upload.py --startup [--repeats 7] [--grid]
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
from typing import Any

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


ROOT = Path(__file__).resolve().parents[1]
PAPER_PLAN = ROOT / "missions" / "paper-6x6" / "paper-6x6.plan"
PAPER_GRID = ROOT / "missions" / "paper-6x6.yaml"
_MSG_MISSION_ITEM_INT = 73


def _is_item(data: bytes) -> bool:
    """Whether a datagram is a MISSION_ITEM_INT frame (MAVLink 2 or 1)."""
    if len(data) >= 10 and data[0] == 0xFD:
        return int.from_bytes(data[7:10], "little") == _MSG_MISSION_ITEM_INT
    return len(data) >= 6 and data[0] == 0xFE and data[5] == _MSG_MISSION_ITEM_INT


def _serve_watched(port_q: mp.Queue, stop: mp.Event, first_item: Any, params: str) -> None:  # type: ignore[type-arg]
    """An emulator that notes (monotonic, shared across processes) when the first MISSION_ITEM_INT arrives."""
    from mavsurv.emulator.params import ParamProfile

    with Emulator(autopilot="px4", profile=ParamProfile(params=params)) as emu:  # type: ignore[arg-type]
        assert emu.dispatcher is not None
        datagram = emu.dispatcher.datagram

        def spy(data: bytes, addr: Any, now: float) -> Any:
            if first_item.value == 0.0 and _is_item(data):
                first_item.value = time.monotonic()
            return datagram(data, addr, now)

        emu.dispatcher.datagram = spy  # type: ignore[method-assign]
        port_q.put(emu.port)
        stop.wait()
        port_q.put(dict(emu.params.read_counts()))


class WatchedVehicle:
    """An emulator in its own process whose first received item is timed (see :func:`_serve_watched`)."""

    def __init__(self, params: str) -> None:
        ctx = mp.get_context("spawn")
        self._q: mp.Queue = ctx.Queue()  # type: ignore[type-arg]
        self._stop = ctx.Event()
        self.first_item = ctx.Value("d", 0.0)
        self._proc = ctx.Process(target=_serve_watched, args=(self._q, self._stop, self.first_item, params),
                                 daemon=True)
        self.reads: dict[str, int] = {}

    def __enter__(self) -> WatchedVehicle:
        self._proc.start()
        self.address = f"127.0.0.1:{self._q.get(timeout=60)}"
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self.reads = self._q.get(timeout=10)
        self._proc.join(timeout=10)


def _startup_run(cmd: list[str], vehicle: WatchedVehicle, expect: str) -> tuple[float, float]:
    """(time to the first item, total) of one client process, both from just before its start."""
    vehicle.first_item.value = 0.0
    t0 = time.monotonic()
    res = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=120, cwd=ROOT)
    total = time.monotonic() - t0
    if res.returncode != 0 or not res.stdout.startswith(expect):
        raise RuntimeError(f"{cmd[1:3]} failed ({res.returncode}): {res.stdout.strip()} {res.stderr.strip()}")
    return vehicle.first_item.value - t0, total


_UPLOAD_IMPORTS = ("import mavsurv.cli, mavsurv.cli.vehicle, mavsurv.mission.formats, mavsurv.link.vehicle_link, "
                   "mavsurv.link.vehicle_facts")


def startup(repeats: int, grid: bool) -> int:
    """``--startup``: the whole upload command, process start included (module docstring)."""
    source = ["--grid", str(PAPER_GRID), "--method", "exact"] if grid else [str(PAPER_PLAN)]
    times: dict[tuple[str, str], list[tuple[float, float]]] = {}
    load0 = os.getloadavg()
    with WatchedVehicle("full") as full, WatchedVehicle("none") as none:
        vehicles = {"emulator": full, "no parameters": none}
        runs = [(c, v) for v in vehicles for c in ("mavsurv", "mavsurv -t1", "mavsdk")]
        imports: list[float] = []
        for i in range(repeats):
            for client, vname in runs[i % len(runs):] + runs[:i % len(runs)]:
                veh = vehicles[vname]
                if client.startswith("mavsurv"):
                    target = ["--target-sysid", "1"] if client.endswith("-t1") else []
                    cmd = [sys.executable, "-m", "mavsurv", "upload", *source, "--udp", veh.address, "-q", *target]
                    expect = "uploaded 23 mission items, verified"
                else:
                    cmd = [sys.executable, str(ROOT / "benchmarks" / "mavsdk_upload_once.py"),
                           f"udpout://{veh.address}", str(PAPER_PLAN)]
                    expect = ""
                times.setdefault((client, vname), []).append(_startup_run(cmd, veh, expect))
            t0 = time.monotonic()  # what the interpreter and the imports of `upload` alone take
            subprocess.run([sys.executable, "-c", _UPLOAD_IMPORTS], check=True, cwd=ROOT)
            imports.append(time.monotonic() - t0)
    load1 = os.getloadavg()
    print(f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
          f"{platform.system()}, {os.cpu_count()} cores; load average {load0[0]:.1f} before, {load1[0]:.1f} after")
    what = "planned in the command from missions/paper-6x6.yaml" if grid else "missions/paper-6x6/paper-6x6.plan"
    print(f"whole upload command, 23-item paper mission ({what}), {repeats} rounds, rotating order:")
    for (client, vname), v in times.items():
        first, total = [a for a, _ in v], [b for _, b in v]
        print(f"  {client:11s} -> {vname:14s} first item median {statistics.median(first):.2f} s   "
              f"total median {statistics.median(total):.2f} s (best {min(total):.2f} s, worst {max(total):.2f} s)")
    print(f"  python -c 'import ...' (the modules upload loads, no work): median {statistics.median(imports):.2f} s")
    print("  (mavsurv -t1: with --target-sysid 1, i.e. without the 1.2 s listening for a second vehicle)")
    for vname in vehicles:
        for client in ("mavsurv", "mavsurv -t1"):
            ours, sdk = times[(client, vname)], times[("mavsdk", vname)]
            ratio = statistics.median([o[1] / s_[1] for o, s_ in zip(ours, sdk, strict=True)])
            print(f"  {client} / mavsdk total time against {vname}: median of rounds {ratio:.2f}x")
    per = {k: v / (2 * repeats) for k, v in none.reads.items()}  # two mavsurv clients a round
    print(f"  PARAM_REQUEST_READs the no-parameter vehicle received per mavsurv upload: {per}")
    return 0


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
    ap.add_argument("--startup", action="store_true", help="time the whole upload command instead (see above)")
    ap.add_argument("--grid", action="store_true", help="with --startup: plan the map in the command")
    args = ap.parse_args()
    if args.startup:
        return startup(7 if args.repeats == 15 else args.repeats, args.grid)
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
