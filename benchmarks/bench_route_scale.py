"""Route objective at site scale: the default method against the exact DP, time, memory and quality.

Seeded random site maps (``mavsurv.survey.random_maps.random_site_map``): 20 m cells,
3-8 rectangular no-fly blocks of up to 5x5 cells plus up to 6 single no-fly cells,
6-8 targets, horizon 150 cut to the planner's 25 M-state limit (108 at 30x30 with 8
targets).  Half the maps are 25x25, half 30x30.  Each map runs in a fresh
subprocess: ``mavsurv plan --json`` through the CLI (the default method, which does
not run the DP unless its learner is capped), with its wall time from the process
launch (start-up and imports included), the time of the ``plan()`` call alone and
the peak RSS at that point; then, in the same process, the exact DP
(``mavsurv.planning.mdp.optimum``, the peer and the yardstick of the quality ratio).

    python3 benchmarks/bench_route_scale.py --maps 100            # the figures in docs/performance.md
    python3 benchmarks/bench_route_scale.py --maps 4 --sizes 25   # a quick look
    python3 benchmarks/bench_route_scale.py --probe 200           # the learner alone, no DP, in-process:
                                                                  # how often it needs more than one trial
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from mavsurv.survey.random_maps import random_site_map

#: The child: ``mavsurv plan --json`` through the CLI (the default method), timed from the
#: child's start to the report, its peak RSS then; then the exact DP, the peer, in the same process.
_CHILD = """
import sys, time, json, io, contextlib, resource
launched = float(sys.argv.pop(1))
import mavsurv.planning.planner as P
real = P.plan
spent = []
def timed(*a, **k):
    t0 = time.perf_counter(); r = real(*a, **k); spent.append(time.perf_counter() - t0); return r
P.plan = timed
from mavsurv.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    try:
        main(sys.argv[1:], standalone_mode=False)
    except SystemExit:
        pass
doc = json.loads(buf.getvalue())
doc["wall_s"] = time.time() - launched
doc["plan_s"] = spent[0]
doc["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
from mavsurv.planning.mdp import PatrolMDP, optimum
from mavsurv.survey.survey_map import SurveyMap
mdp = PatrolMDP.from_map(SurveyMap.from_yaml(sys.argv[3]))
t0 = time.perf_counter()
doc["optimum"] = optimum(mdp).reward
doc["exact_s"] = time.perf_counter() - t0
doc["exact_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(doc))
"""


def _run(map_path: Path) -> dict[str, object]:
    """The child's report: the default's plan --json document with wall_s, plan_s, rss_mb, then the DP's."""
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, repr(time.time()), "plan", "--grid", str(map_path), "--json", "-q"],
        capture_output=True, text=True, check=False,
    )
    if proc.returncode != 0:
        raise SystemExit(f"{map_path}: exit {proc.returncode}: {proc.stderr.strip()}")
    return json.loads(proc.stdout.splitlines()[-1])


def probe(n: int, sizes: list[int]) -> None:
    """RTDP alone on ``n`` maps per size (``6 + seed % 3`` targets): trials, backups, start bound."""
    from mavsurv.planning.learners.rtdp import learn_rtdp
    from mavsurv.planning.mdp import PatrolMDP

    multi = []
    for side in sizes:
        for seed in range(n):
            mdp = PatrolMDP.from_map(random_site_map(seed, rows=side, cols=side, n_targets=6 + seed % 3))
            out = learn_rtdp(mdp, 0, max_steps=5_000_000, record_history=False)
            assert out.converged, (side, seed)
            if out.trials > 1:
                multi.append((side, seed, out.trials, out.steps, out.start_bound, out.reward))
    print(f"{len(sizes) * n} maps, {len(multi)} needed more than one trial:")
    for side, seed, trials, steps, h0, reward in multi:
        print(f"  {side}x{side} seed {seed}: {trials} trials, {steps:,} backups, start bound {h0:.2f}, reward {reward:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0, help="first map seed")
    ap.add_argument("--sizes", type=int, nargs="+", default=[25, 30], help="map sides, used in turn")
    ap.add_argument("--probe", type=int, default=0, help="run the learner alone on this many maps per size")
    args = ap.parse_args()
    if args.probe:
        probe(args.probe, args.sizes)
        return
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}, {os.cpu_count()} cores")
    print("| map | targets | horizon | states | default wall s | default plan() s | default peak MB | value from "
          "| trials | backups | exact DP s | peak MB with DP | plan() default / DP | reward / optimum "
          "| start bound = optimum |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.maps):
            seed = args.seed + i
            side = args.sizes[i % len(args.sizes)]
            n_t = 6 + (i // len(args.sizes)) % 3
            m = random_site_map(seed, rows=side, cols=side, n_targets=n_t)
            p = Path(tmp) / f"{m.name}.yaml"
            p.write_text(yaml.safe_dump(m.to_dict()))
            im = _run(p)
            t_im, p_im, mb_im = float(im["wall_s"]), float(im["plan_s"]), float(im["rss_mb"])  # type: ignore[arg-type]
            best, p_ex = float(im["optimum"]), float(im["exact_s"])  # type: ignore[arg-type]
            ratio = float(im["reward"]) / best  # type: ignore[arg-type]
            extra = im.get("extra", {})
            assert isinstance(extra, dict)
            tight = abs(float(extra.get("start_bound", float("nan"))) - best) < 1e-9
            states = side * side * (1 << n_t) * m.horizon
            rows.append((t_im, mb_im, p_ex, ratio, im["value_source"], tight, extra.get("trials", 0), p_im, p_ex))
            print(f"| {m.name} | {n_t} | {m.horizon} | {states:,} | {t_im:.2f} | {p_im:.3f} | {mb_im:.0f} "
                  f"| {im['value_source']} | {extra.get('trials', '-')} | {im['iterations']:,} | {p_ex:.2f} "
                  f"| {float(im['exact_rss_mb']):.0f} | {p_im / p_ex:.4f} | {ratio:.6f} | {'yes' if tight else 'no'} |",  # type: ignore[arg-type]
                  flush=True)
    n = len(rows)
    t_sorted = sorted(r[0] for r in rows)
    print()
    print(f"maps {n}; reward / optimum: min {min(r[3] for r in rows):.6f}, "
          f"{sum(r[3] >= 0.999 for r in rows)}/{n} >= 0.999, {sum(r[3] == 1.0 for r in rows)}/{n} = 1")
    print(f"value from: {', '.join(f'{s} {sum(r[4] == s for r in rows)}' for s in ('learner', 'fallback-exact'))}; "
          f"start bound already the optimum on {sum(r[5] for r in rows)}/{n} maps; "
          f"more than one trial on {sum(int(r[6]) > 1 for r in rows)}/{n}")
    print(f"default wall s: median {t_sorted[n // 2]:.2f}, max {t_sorted[-1]:.2f}; plan() s median "
          f"{sorted(r[7] for r in rows)[n // 2]:.3f}, max {max(r[7] for r in rows):.3f}; peak RSS MB max "
          f"{max(r[1] for r in rows):.0f}")
    print(f"exact DP s: median {sorted(r[8] for r in rows)[n // 2]:.2f}, max {max(r[8] for r in rows):.2f}; "
          f"plan() default / exact median "
          f"{sorted(r[7] / r[8] for r in rows)[n // 2]:.4f}, max {max(r[7] / r[8] for r in rows):.4f}")


if __name__ == "__main__":
    main()
