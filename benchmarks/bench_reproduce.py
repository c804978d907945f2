"""reproduce() wall time on one and on two worker threads, same trials, same process.

Runs the paper's Table II trials (methods "paper" and "scheduled", ``--trials`` each,
seed 0) once with ``workers=1`` and once with ``workers=2`` and prints wall time, the
process's CPU time and the scaling, with the load average before each run (other jobs
on the machine slow the run that shares the cores with them).  Results do not depend
on the worker count; the script checks that the two runs' rewards are identical.

    python benchmarks/bench_reproduce.py [--trials 500]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=500, help="trials per method")
    args = ap.parse_args(argv)

    from mavsurv.planning.reproduce import reproduce
    from mavsurv.survey.survey_map import SurveyMap

    m = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    reproduce(m, trials=2, methods=("paper",), workers=1)  # numba cache load, not timed
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    rows = {}
    for workers in (1, 2):
        load = os.getloadavg()[0]
        c0, t0 = time.process_time(), time.perf_counter()
        res = reproduce(m, trials=args.trials, methods=("paper", "scheduled"), workers=workers)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rows[workers] = (wall, res)
        print(f"workers={workers}: {wall:6.1f} s wall, {cpu:6.1f} s CPU ({cpu / wall:4.0%} of one core), "
              f"load average before {load:.1f}")
    same = all(rows[1][1].methods[k].rewards == rows[2][1].methods[k].rewards for k in ("paper", "scheduled"))
    print(f"scaling 1 -> 2 threads: {rows[1][0] / rows[2][0]:.2f}x (results identical: {same})")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
