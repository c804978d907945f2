"""Route objective at 10 M states: the default method against the exact DP, time and memory.

Seeded 20x20 maps with 8 targets, horizon 100 and no-fly cells (10.24 M states).
Each map is planned twice in fresh subprocesses: ``mavsurv plan --method improved``
(learning, plus the exact optimum it reports beside the route) and ``--method exact``
(the DP alone, the peer).  Prints wall time, peak RSS and reward; the learner must
equal the optimum.

    python3 benchmarks/bench_route_scale.py --maps 3
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from mavsurv.survey.random_maps import random_map


def _run(map_path: Path, method: str) -> tuple[dict[str, object], float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "mavsurv", "plan", "--grid", str(map_path), "--method", method, "--json", "-q"],
        capture_output=True, text=True, check=True,
    )
    wall = time.perf_counter() - t0
    # ru_maxrss of children is the largest child so far: run the big one first or read per call
    peak_mb = max(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, before) / 1024
    return json.loads(proc.stdout), wall, peak_mb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=3)
    ap.add_argument("--seed", type=int, default=100)
    args = ap.parse_args()
    print("map seed | states | improved s | improved peak MB | exact s | improved/exact time | reward = optimum")
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.maps):
            m = random_map(args.seed + i, rows=20, cols=20, n_targets=8, max_no_fly=30, horizon=100)
            p = Path(tmp) / f"{m.name}.yaml"
            p.write_text(yaml.safe_dump(m.to_dict()))
            ex, t_ex, _ = _run(p, "exact")
            im, t_im, rss = _run(p, "improved")
            states = 400 * 256 * 100
            ok = im["reward"] == ex["reward"] == im["optimal_reward"]
            print(f"{args.seed + i} | {states:,} | {t_im:.1f} | {rss:.0f} | {t_ex:.1f} | {t_im / t_ex:.2f} | {ok}")


if __name__ == "__main__":
    main()
