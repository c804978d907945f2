"""A cold first `mavsurv plan` (empty numba cache) and a warm one, against past revisions in the same run.

Each round runs, for this checkout and every ``--baseline REV`` (extracted with
``git archive``), ``mavsurv plan --grid MAP -q`` twice in a fresh process: first
with ``NUMBA_CACHE_DIR`` pointing at a new empty folder (cold: numba compiles),
then again with that folder (warm: numba loads its cache).  It prints the median
wall and CPU time (user + system of the child) per revision, the ratios to this
checkout, the load average before each round, and what the cold run said on
stderr (the first-run note).  CPU time is the steadier figure on a shared machine.

    python benchmarks/bench_cold_start.py [--rounds 3] [--method improved] [--baseline 4d587bc]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import ROOT, env_for, short, tree


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _plan(root: Path, cache: Path, map_path: Path, method: str) -> tuple[float, float, str]:
    cmd = [sys.executable, "-m", "mavsurv.cli",
           "plan", "--grid", str(map_path), "--method", method, "-q"]
    c0, t0 = _child_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, env=env_for(root, NUMBA_CACHE_DIR=str(cache)), capture_output=True, text=True,
                          cwd=root, check=False)
    wall, cpu = time.perf_counter() - t0, _child_cpu() - c0
    if proc.returncode != 0:
        raise SystemExit(f"plan failed in {root}:\n{proc.stderr}")
    note = "; ".join(ln for ln in proc.stderr.splitlines() if "compil" in ln)
    return wall, cpu, note


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--method", default="improved")
    ap.add_argument("--map", default=str(ROOT / "missions" / "paper-6x6.yaml"))
    ap.add_argument("--baseline", action="append", default=[], metavar="REV")
    args = ap.parse_args(argv)
    map_path = Path(args.map).resolve()
    roots = {"this checkout": ROOT, **{short(r): tree(r) for r in args.baseline}}
    rows: dict[str, dict[str, list[float]]] = {k: {"cold_wall": [], "cold_cpu": [], "warm_wall": [], "warm_cpu": []}
                                               for k in roots}
    notes: dict[str, str] = {}
    loads = []
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    for _ in range(args.rounds):
        loads.append(os.getloadavg()[0])
        for name, root in roots.items():
            with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
                w, c, notes[name] = _plan(root, Path(cache), map_path, args.method)
                rows[name]["cold_wall"].append(w)
                rows[name]["cold_cpu"].append(c)
                w, c, _ = _plan(root, Path(cache), map_path, args.method)
                rows[name]["warm_wall"].append(w)
                rows[name]["warm_cpu"].append(c)
    print(f"mavsurv plan --grid {map_path.name} --method {args.method} -q; {args.rounds} rounds, "
          f"load average before each: {', '.join(f'{x:.1f}' for x in loads)}; medians:")
    med = {k: {f: statistics.median(v) for f, v in r.items()} for k, r in rows.items()}
    me = med["this checkout"]
    for name, m in med.items():
        ratio = "" if name == "this checkout" else (
            f"   cold CPU {m['cold_cpu'] / me['cold_cpu']:.2f}x this checkout's, "
            f"compile CPU {(m['cold_cpu'] - m['warm_cpu']) / max(me['cold_cpu'] - me['warm_cpu'], 1e-9):.2f}x")
        print(f"  {name:<14} cold {m['cold_wall']:5.2f} s wall {m['cold_cpu']:5.2f} s CPU | warm {m['warm_wall']:5.2f} s "
              f"wall {m['warm_cpu']:5.2f} s CPU | compile ~{m['cold_cpu'] - m['warm_cpu']:.2f} CPU-s{ratio}")
        print(f"  {'':<14} cold run's stderr: {notes[name] or '(nothing about compiling)'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
