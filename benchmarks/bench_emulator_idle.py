"""Idle emulator CPU: the share of one core a landed, disarmed ``mavsurv emulate`` process uses.

    python benchmarks/bench_emulator_idle.py                       # this checkout, 20 s per case
    python benchmarks/bench_emulator_idle.py --peer /work/main     # and another checkout, same run
    python benchmarks/bench_emulator_idle.py --vehicles 3          # a fleet of 3 on one port (this checkout)

Two cases: nobody connected, and a pymavlink ground station connected but idle
(a HEARTBEAT a second, every received message drained).  Each case starts
``python -m mavsurv emulate`` in its own process, waits for its start-up line and
``--warmup-s`` more (start-up imports are not idle time), then reads
the process's CPU time (utime + stime, ``/proc/PID/stat``) over ``--seconds`` of
wall time: CPU % = CPU seconds / wall seconds.  ``--peer DIR`` measures the
emulator of another checkout (its ``DIR`` put first on PYTHONPATH) in the same
run, so the figures compare on the same machine load; the load average
(``os.getloadavg``) is printed beside them.  Linux only (``/proc``).
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cpu_s(pid: int) -> float:
    """utime + stime of a process in seconds (/proc/PID/stat fields 14 and 15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _client(port: int, stop: threading.Event) -> None:
    """An idle ground station: a HEARTBEAT a second, everything received drained."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255)
    next_hb = 0.0
    while not stop.is_set():
        now = time.monotonic()
        if now >= next_hb:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # GCS, MAV_AUTOPILOT_INVALID
            next_hb = now + 1.0
        conn.recv_match(blocking=True, timeout=0.1)
    conn.close()


def measure(src: Path, *, connected: bool, seconds: float, warmup_s: float, speedup: float,
            vehicles: int = 1) -> float:
    """CPU % of one core of an idle emulator from checkout ``src``."""
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "emulate", "--udpin", f"127.0.0.1:{port}",
                             "--speedup", str(speedup), *(["--vehicles", str(vehicles)] if vehicles > 1 else [])],
                            env=env, cwd=src,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    stop = threading.Event()
    client = threading.Thread(target=_client, args=(port, stop), daemon=True) if connected else None
    try:
        assert proc.stderr is not None
        for line in proc.stderr:  # the start-up line: imports done, the vehicle is up
            if "Ctrl-C stops" in line:
                break
        else:
            raise SystemExit(f"mavsurv emulate from {src} did not start")
        threading.Thread(target=proc.stderr.read, daemon=True).start()
        if client is not None:
            client.start()
        time.sleep(warmup_s)
        c0, t0 = _cpu_s(proc.pid), time.monotonic()
        time.sleep(seconds)
        c1, t1 = _cpu_s(proc.pid), time.monotonic()
    finally:
        stop.set()
        if client is not None:
            client.join(timeout=2.0)
        proc.terminate()
        proc.wait(timeout=10.0)
    return 100.0 * (c1 - c0) / (t1 - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="measured wall seconds per case")
    ap.add_argument("--warmup-s", type=float, default=3.0, help="wall seconds after the start-up line before measuring")
    ap.add_argument("--speedup", type=float, default=1.0, help="the emulator's --speedup")
    ap.add_argument("--peer", type=Path, default=None, help="another checkout to measure in the same run")
    ap.add_argument("--vehicles", type=int, default=1, help="a fleet of N on one port (this checkout only; the "
                                                             "peer runs one vehicle)")
    args = ap.parse_args()
    sources = [("this checkout", ROOT)] + ([("peer " + str(args.peer), args.peer.resolve())] if args.peer else [])
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs, speed-up {args.speedup:g}, "
          f"{args.seconds:g} s per case, {args.vehicles} vehicle(s) in this checkout")
    print(f"| case | {' | '.join(name for name, _ in sources)} |")
    print(f"|---|{'---|' * len(sources)}")
    for connected in (False, True):
        cpu = [measure(src, connected=connected, seconds=args.seconds, warmup_s=args.warmup_s, speedup=args.speedup,
                       vehicles=args.vehicles if src == ROOT else 1) for _, src in sources]
        case = "idle GCS connected" if connected else "nobody connected"
        print(f"| {case} | {' | '.join(f'{c:.2f} % of a core' for c in cpu)} |", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
