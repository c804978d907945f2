"""Benchmark of the fleet planner (issue 19 item 6, planning half): ratios against every baseline in one run.

Two seeded scenarios (``mavsurv.survey.random_maps.random_patrol_map``, no-fly blocks):

* **A** — 100 x 100 cells of 10 m, 40 targets (tour, equal weights), 3 drones, no spare,
  endurance 1200 s, swap 180 s;
* **B** — 50 x 50 cells of 10 m, 20 weighted targets (patrol, weights 1-3), 2 drones + 1
  spare, endurance 1200 s, swap 180 s.

Per map: the default planner (``plan_fleet``, ``method="improved"``, work budgets: what
``mavsurv plan`` runs) with its wall time; OR-Tools min-max alone given 60 s; and, at
equal time, the learner alone (started from the split) against OR-Tools and PyVRP given the
learner's wall time (whole seconds, at least 1).  Every value is the fleet-wide worst
weighted lag with relief, each partition's loops and schedule built the same way.  The
machine's load (``os.getloadavg``) is printed beside each row.

    python3 benchmarks/bench_fleet.py                 # 3 seeds per scenario (~15 min on 2 busy cores)
    python3 benchmarks/bench_fleet.py --seeds 1 --json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from typing import Any

SCENARIOS = {
    "A": {"rows": 100, "k": 40, "objective": "tour", "weighted": False, "drones": 3, "spares": 0},
    "B": {"rows": 50, "k": 20, "objective": "patrol", "weighted": True, "drones": 2, "spares": 1},
}
ENDURANCE_S, SWAP_S = 1200.0, 180.0


def _map(sc: dict[str, Any], seed: int) -> Any:
    from mavsurv.survey.random_maps import random_patrol_map

    n = sc["rows"]
    return random_patrol_map(seed, rows=n, cols=n, n_targets=sc["k"], n_blocks=max(2, n // 10), max_block=8,
                             objective=sc["objective"], weighted=sc["weighted"])


def _timed(fn: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def run_one(name: str, seed: int) -> dict[str, Any]:
    from mavsurv.planning.fleet.plan import plan_fleet
    from mavsurv.survey.fleet_spec import FleetSpec

    sc = SCENARIOS[name]
    smap = _map(sc, seed)
    spec = FleetSpec(drones=sc["drones"], endurance_s=ENDURANCE_S, swap_s=SWAP_S, spares=sc["spares"])
    row: dict[str, Any] = {"scenario": name, "seed": seed, "load_1min": round(os.getloadavg()[0], 2)}
    plan, dt = _timed(lambda: plan_fleet(smap, spec, seed=seed))
    row.update(default_value_s=plan.worst_weighted_time_lag_s, default_time_s=dt, default_solver=plan.solver,
               lower_bound_s=plan.lower_bound,
               solvers={k: v["value_s"] for k, v in plan.stats["solvers"].items()})
    ort60, dt60 = _timed(lambda: plan_fleet(smap, spec, seed=seed, method="ortools", time_limit_s=60.0))
    row.update(ortools60_value_s=ort60.worst_weighted_time_lag_s, ortools60_time_s=dt60)
    learned, tl = _timed(lambda: plan_fleet(smap, spec, seed=seed, method="learner"))
    budget = max(1.0, float(math.ceil(tl)))
    ort_eq = plan_fleet(smap, spec, seed=seed, method="ortools", time_limit_s=budget)
    vrp_eq = plan_fleet(smap, spec, seed=seed, method="pyvrp", time_limit_s=budget)
    row.update(learner_value_s=learned.worst_weighted_time_lag_s, learner_solver=learned.solver, learner_time_s=tl,
               equal_budget_s=budget, ortools_eq_value_s=ort_eq.worst_weighted_time_lag_s,
               pyvrp_eq_value_s=vrp_eq.worst_weighted_time_lag_s)
    row["load_1min_end"] = round(os.getloadavg()[0], 2)
    return row


def _ratio(a: float, b: float) -> str:
    return f"{a / b:.3f}" if b and math.isfinite(a) and math.isfinite(b) else "-"


def table(rows: list[dict[str, Any]]) -> str:
    out = ["| map | seed | default (solver) | time s | / OR-Tools 60 s | / split | / PyVRP | gap to bound "
           "| learner alone / OR-Tools, / PyVRP at its time (s) | load |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v = r["default_value_s"]
        out.append(
            f"| {r['scenario']} | {r['seed']} | {v:.1f} s ({r['default_solver']}) | {r['default_time_s']:.1f} "
            f"| {_ratio(v, r['ortools60_value_s'])} | {_ratio(v, r['solvers'].get('split') or math.nan)} "
            f"| {_ratio(v, r['solvers'].get('pyvrp') or math.nan)} | {v / r['lower_bound_s'] - 1:.2f} "
            f"| {_ratio(r['learner_value_s'], r['ortools_eq_value_s'])}, {_ratio(r['learner_value_s'], r['pyvrp_eq_value_s'])}"
            f" ({r['equal_budget_s']:.0f}) | {r['load_1min']}-{r['load_1min_end']} |")
    for name in SCENARIOS:
        sel = [r for r in rows if r["scenario"] == name]
        if sel:
            out.append(f"| {name} | mean | | {statistics.mean(r['default_time_s'] for r in sel):.1f} "
                       f"| {statistics.mean(r['default_value_s'] / r['ortools60_value_s'] for r in sel):.3f} "
                       f"| | | | | |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--only", choices=sorted(SCENARIOS), default=None)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON too")
    args = ap.parse_args()
    rows = []
    for name in SCENARIOS:
        if args.only and name != args.only:
            continue
        for seed in range(1, args.seeds + 1):
            rows.append(run_one(name, seed))
            print(json.dumps(rows[-1]), flush=True)
    print(table(rows))
    if args.json:
        print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
