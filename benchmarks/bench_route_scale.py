"""Route objective at site scale: the default method against the exact DP, time, memory and quality.

Seeded random site maps (``mavsurv.survey.random_maps.random_site_map``): 20 m cells,
3-8 rectangular no-fly blocks of up to 5x5 cells plus up to 6 single no-fly cells,
6-8 targets, horizon 150 cut to the planner's 25 M-state limit (108 at 30x30 with 8
targets).  Half the maps are 25x25, half 30x30.  Each map is planned twice, each in
a fresh subprocess: ``mavsurv plan --json`` (the default method, which does not run
the DP unless its learner is capped) and ``--method exact`` (the DP alone, the peer),
with each child's own wall time (start-up and imports included) and peak RSS
(``os.wait4``), and the time of the ``plan()`` call alone inside it.

    python3 benchmarks/bench_route_scale.py --maps 100            # the figures in docs/performance.md
    python3 benchmarks/bench_route_scale.py --maps 4 --sizes 25   # a quick look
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

#: The child: ``mavsurv plan --json`` through the CLI, with the planning call alone timed too.
_CHILD = """
import sys, time, json, io, contextlib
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
doc = json.loads(buf.getvalue()); doc["plan_s"] = spent[0]
print(json.dumps(doc))
"""


def _run(map_path: Path, method: str) -> tuple[dict[str, object], float, float]:
    """(plan --json document with ``plan_s``, wall s, peak RSS MB) of one child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-c", _CHILD, "plan", "--grid", str(map_path), "--method", method, "--json", "-q"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    out, err = proc.stdout.read(), proc.stderr.read()  # type: ignore[union-attr]
    _pid, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{map_path}: {method}: exit {proc.returncode}: {err.strip()}")
    return json.loads(out), wall, usage.ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0, help="first map seed")
    ap.add_argument("--sizes", type=int, nargs="+", default=[25, 30], help="map sides, used in turn")
    args = ap.parse_args()
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}, {os.cpu_count()} cores")
    print("| map | targets | horizon | states | default wall s | default plan() s | default MB | value from | trials "
          "| backups | exact wall s | exact plan() s | exact MB | plan() default / exact | reward / optimum "
          "| start bound = optimum |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.maps):
            seed = args.seed + i
            side = args.sizes[i % len(args.sizes)]
            n_t = 6 + (i // len(args.sizes)) % 3
            m = random_site_map(seed, rows=side, cols=side, n_targets=n_t)
            p = Path(tmp) / f"{m.name}.yaml"
            p.write_text(yaml.safe_dump(m.to_dict()))
            im, t_im, mb_im = _run(p, "improved")
            ex, t_ex, mb_ex = _run(p, "exact")
            ratio = float(im["reward"]) / float(ex["reward"])  # type: ignore[arg-type]
            extra = im.get("extra", {})
            assert isinstance(extra, dict)
            tight = abs(float(extra.get("start_bound", float("nan"))) - float(ex["reward"])) < 1e-9  # type: ignore[arg-type]
            states = side * side * (1 << n_t) * m.horizon
            p_im, p_ex = float(im["plan_s"]), float(ex["plan_s"])  # type: ignore[arg-type]
            rows.append((t_im, mb_im, t_ex, ratio, im["value_source"], tight, extra.get("trials", 0), p_im, p_ex))
            print(f"| {m.name} | {n_t} | {m.horizon} | {states:,} | {t_im:.2f} | {p_im:.3f} | {mb_im:.0f} "
                  f"| {im['value_source']} | {extra.get('trials', '-')} | {im['iterations']:,} | {t_ex:.2f} "
                  f"| {p_ex:.2f} | {mb_ex:.0f} | {p_im / p_ex:.4f} | {ratio:.6f} | {'yes' if tight else 'no'} |",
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
    print(f"exact wall s: median {sorted(r[2] for r in rows)[n // 2]:.2f}, max {max(r[2] for r in rows):.2f}; "
          f"plan() s median {sorted(r[8] for r in rows)[n // 2]:.2f}; plan() default / exact median "
          f"{sorted(r[7] / r[8] for r in rows)[n // 2]:.4f}, max {max(r[7] / r[8] for r in rows):.4f}")


if __name__ == "__main__":
    main()
