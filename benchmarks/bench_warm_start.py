"""Benchmark of ``plan --warm-start``: a re-plan after a site change against a cold plan of the changed map.

Issue 18 item 5.  Seeded 100×100 maps with 40 targets (``random_patrol_map``, as
``bench_patrol.py``'s), objectives ``tour`` and ``patrol`` (weights 1–3).  Each map
is planned cold (``plan_loop``, the default planner), its warm-start record taken
through the same JSON round trip as ``plan --out`` writes (``warm_from_plan``),
and then, for every change of ``mavsurv.survey.site_changes`` (a target added,
moved, removed, a weight changed, a 2×2 no-fly block on the old loop), the changed
map is planned cold and re-planned warm (``replan_loop``), one after the other in
the same process.  Reported per change: wall-time ratio cold / warm (whole
``plan_loop`` / ``replan_loop``, graphs and legs included), value ratio warm /
cold (1.0000 = equal), bound ratio warm / cold, and the work of each: 1-tree steps
(minimum spanning trees; the cold plan's steps replayed on the same legs),
Dijkstra sources and, for a patrol, the pass-count learner's trials (a warm
re-plan seeds it from the old plan's record, ``mavsurv/planning/patrol/pass_seed.py``) and the
pass-rate LP's solves (a warm re-plan starts it from the old plan's cut sets).

    python3 benchmarks/bench_warm_start.py              # 5 seeds (~2 min on 2 busy cores)
    python3 benchmarks/bench_warm_start.py --seeds 2 --targets 20
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Any


def _cold_bound_steps(lp: Any) -> int:
    """The steps the cold plan's 1-tree took (replayed: the same costs, the same upper bound)."""
    from mavsurv.planning.patrol.baselines import lkh_tour
    from mavsurv.planning.patrol.multipliers import lagrangian_one_tree
    from mavsurv.planning.patrol.plan import HELD_KARP_TARGETS

    k = lp.route.survey_map.n_targets
    if k <= HELD_KARP_TARGETS:
        return 0
    cost = lp.leg_costs[:k, :k] / (1.0 if lp.objective == "tour" else lp.speed_m_s)
    return lagrangian_one_tree(cost, lkh_tour(cost).length).steps  # as plan._tour: LKH, then its bound


def run(seeds: int, k: int, n: int) -> list[dict[str, Any]]:
    from mavsurv.planning.patrol.plan import plan_loop
    from mavsurv.planning.patrol.replan import replan_loop
    from mavsurv.planning.patrol.warm import warm_from_plan
    from mavsurv.survey.random_maps import random_patrol_map
    from mavsurv.survey.site_changes import SITE_CHANGES, changed_map

    rows = []
    for objective in ("tour", "patrol"):
        for seed in range(seeds):
            smap = random_patrol_map(seed, rows=n, cols=n, n_targets=k, n_blocks=max(2, n // 5),
                                     max_block=max(2, n // 8), objective=objective, weighted=objective == "patrol")
            old = plan_loop(smap)
            warm = warm_from_plan(old)
            for kind in SITE_CHANGES:
                new_map = changed_map(smap, kind, seed, near=old.loop)
                t0 = time.perf_counter()
                cold = plan_loop(new_map)
                t1 = time.perf_counter()
                hot = replan_loop(new_map, warm)
                t2 = time.perf_counter()
                sources_cold = (2 if objective == "tour" else 3) * k + (4 if objective == "tour" else 6)
                rows.append({"objective": objective, "seed": seed, "change": kind, "cold_s": t1 - t0,
                             "warm_s": t2 - t1, "value": hot.value / cold.value,
                             "bound": hot.lower_bound / cold.lower_bound, "solver": hot.solver,
                             "steps_cold": _cold_bound_steps(cold), "steps_warm": hot.stats.get("bound_steps", 0),
                             "dijkstra_cold": sources_cold, "dijkstra_warm": hot.stats["dijkstra_sources"],
                             "trials_cold": cold.stats.get("pass_trials", 0),
                             "trials_warm": hot.stats.get("pass_trials", 0),
                             "lp_cold": cold.stats.get("lp_solves", 0), "lp_warm": hot.stats.get("lp_solves", 0)})
    return rows


def table(rows: list[dict[str, Any]]) -> list[str]:
    out = ["| objective | change | cold / warm time (median, min) | warm / cold value (worst) | warm / cold bound "
           "(worst) | 1-tree steps cold → warm (median) | Dijkstra sources cold → warm (median) | learner trials cold → "
           "warm (median) | LP solves cold → warm (median) | solvers |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    keys = sorted({(r["objective"], r["change"]) for r in rows}, key=lambda x: (x[0] != "tour", x[1]))
    for obj, kind in keys:
        rs = [r for r in rows if r["objective"] == obj and r["change"] == kind]
        ratios = [r["cold_s"] / r["warm_s"] for r in rs]
        solvers = sorted({r["solver"].split(" (")[0] for r in rs})
        out.append(f"| {obj} | {kind} | {statistics.median(ratios):.1f}× ({min(ratios):.1f}×) | "
                   f"{max(r['value'] for r in rs):.4f} | {min(r['bound'] for r in rs):.4f} | "
                   f"{statistics.median(r['steps_cold'] for r in rs):.0f} → "
                   f"{statistics.median(r['steps_warm'] for r in rs):.0f} | "
                   f"{statistics.median(r['dijkstra_cold'] for r in rs):.0f} → "
                   f"{statistics.median(r['dijkstra_warm'] for r in rs):.0f} | "
                   f"{statistics.median(r['trials_cold'] for r in rs):.0f} → "
                   f"{statistics.median(r['trials_warm'] for r in rs):.0f} | "
                   f"{statistics.median(r['lp_cold'] for r in rs):.0f} → "
                   f"{statistics.median(r['lp_warm'] for r in rs):.0f} | {', '.join(solvers)} |")
    for r in rows:  # every re-plan, for the record of which change missed what
        out.append(f"    {r['objective']} seed {r['seed']} {r['change']}: {r['cold_s'] / r['warm_s']:.1f}×, "
                   f"value {r['value']:.4f}, {r['solver']}")
    all_r = [r["cold_s"] / r["warm_s"] for r in rows]
    total = sum(r["cold_s"] for r in rows) / sum(r["warm_s"] for r in rows)
    out.append("")
    out.append(f"all {len(rows)} re-plans: median {statistics.median(all_r):.1f}×, total time ratio {total:.1f}×, "
               f"worst value ratio {max(r['value'] for r in rows):.4f}; load {os.getloadavg()[0]:.2f}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--targets", type=int, default=40)
    ap.add_argument("--size", type=int, default=100)
    args = ap.parse_args()
    print(f"load before: {os.getloadavg()[0]:.2f}")
    rows = run(args.seeds, args.targets, args.size)
    print("\n".join(table(rows)))


if __name__ == "__main__":
    main()
