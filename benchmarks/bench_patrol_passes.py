"""Benchmark of the weighted patrol above 8 targets and of its certificates (issue 18 items 3 and 4).

Seeded weighted maps (``random_patrol_map(..., weighted=True, max_weight=5)``: weights
1–5; n×n cells of 10 m with n/5 no-fly blocks of up to n/8 cells a side, as
``bench_patrol.py``) with 20 (50×50), 40 and 100 (100×100) targets.  Per map, in one
process, one after the other:

* **heuristic**: ``plan_loop(patrol_solver="insertion")``, today's tour (LKH-3) +
  ``insert_passes``;
* **default**: ``plan_loop()``, the pass-count learner against that heuristic
  (``mavsurv.planning.patrol.pass_learner``); its value / the heuristic's, as flown
  (``evaluate_loop``), its label and whole-plan wall time;
* **equal time**, each given the wall time ``t`` of the pass-count learner itself (model
  values, the same leg matrix and LKH-3 tour): the heuristic with random restarts
  (random tours, 2-opt/Or-opt, ``insert_passes``, best kept); the same pass-count
  construction with uniformly random decisions and no values (``learn=False``), then the
  same polish; and the prior sweep alone (its first trials, no learned value), polished.
  "learner / this" below 1: the learner is better;
* **bounds**: the plan's bound now (the largest of the combinatorial bound — round
  trips, triples, windows, intervals, pass counts, from the plan's stats — and the
  pass-rate LP with shuttle terms, ``lp_bound``, HiGHS), the bound before issue 18
  (``windows=False``), the LP with out-and-back legs (as before the reduction, 20 s
  cap, up to 40 targets) and without them (no shuttle terms), each as the gap
  ``value / bound − 1`` of the default plan's loop; and the harbour map.

    python3 benchmarks/bench_patrol_passes.py              # 5 maps each of 20 and 40 targets, 3 of 100
    python3 benchmarks/bench_patrol_passes.py --maps 2     # quicker
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

SIZES = [(50, 20), (100, 40), (100, 100)]


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def _restarts_insertion(cost: Any, weights: Any, ret: Any, seed: int, budget_s: float) -> tuple[float, int]:
    """Random tours + 2-opt/Or-opt + ``insert_passes``, best model value within ``budget_s`` (≥ 1 restart)."""
    from mavsurv.planning.patrol.patrol_learner import insert_passes, model_for, objective
    from mavsurv.planning.patrol.polish import polish

    rng = np.random.default_rng(seed)
    k = cost.shape[0]
    model = model_for(cost, weights, ret, 0.0, 2 * k)
    best, n = np.inf, 0
    deadline = time.perf_counter() + budget_s
    while n == 0 or time.perf_counter() < deadline:
        n += 1
        tour = polish([0, *(int(x) + 1 for x in rng.permutation(k - 1))], cost)
        best = min(best, objective(insert_passes(tuple(tour), model), model))
    return float(best), n


def one_map(n: int, k: int, seed: int) -> dict[str, Any]:
    """Every figure of one map (module text)."""
    from mavsurv.planning.patrol import plan_loop
    from mavsurv.planning.patrol.baselines import lkh_tour
    from mavsurv.planning.patrol.bounds import one_tree_bound, patrol_bound
    from mavsurv.planning.patrol.graph import MoveGraph
    from mavsurv.planning.patrol.loop import sequence_length
    from mavsurv.planning.patrol.lp_bound import plan_rounds, rate_lp_bound
    from mavsurv.planning.patrol.pass_learner import PRIOR_TRIALS, learn_passes
    from mavsurv.survey.random_maps import random_patrol_map

    smap = random_patrol_map(seed, rows=n, cols=n, n_targets=k, n_blocks=max(2, n // 5), max_block=max(2, n // 8),
                             objective="patrol", weighted=True, max_weight=5)
    heur = plan_loop(smap, patrol_solver="insertion", seed=seed)
    t0 = time.perf_counter()
    plan = plan_loop(smap, seed=seed)
    plan_s = time.perf_counter() - t0
    speed, hold = plan.speed_m_s, plan.hold_s
    cost = MoveGraph.build(smap, hold_m=hold * speed).terminal_distances()[:k, :k] / speed
    w = np.array([t.weight for t in smap.targets], dtype=float)
    ret = np.full(k, 2.0 * smap.grid.cell_size_m / speed + hold)
    tour = list(lkh_tour(cost).order)
    t0 = time.perf_counter()
    learned = learn_passes(cost, w, tour, seed)
    t_learn = time.perf_counter() - t0
    rand = learn_passes(cost, w, tour, seed, learn=False, trials=10**9, time_limit_s=t_learn)
    sweep = learn_passes(cost, w, tour, seed, trials=PRIOR_TRIALS)
    restarts, n_restarts = _restarts_insertion(cost, w, ret, seed, t_learn)
    length = sequence_length(tour, cost)
    old = patrol_bound(cost, w, ret, one_tree_bound(cost, length), length, windows=False)
    comb = float(plan.stats["combinatorial_bound_s"])
    t0 = time.perf_counter()
    lp_self = rate_lp_bound(cost, w, ret, self_legs=True, time_limit_s=20.0) if k <= 40 else float("nan")
    lp_self_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    lp_plain = rate_lp_bound(cost, w, ret, rounds=plan_rounds(k))
    lp_s = time.perf_counter() - t0
    return {"map": f"{n}x{n}, {k}", "seed": seed, "default/heur": plan.value / heur.value, "solver": plan.solver,
            "plan_s": plan_s, "learn_s": t_learn, "vs_restarts": learned.value / restarts, "restarts": n_restarts,
            "vs_random": learned.value / rand.value, "vs_sweep": learned.value / sweep.value,
            "learned": learned.learned, "gap": plan.gap, "gap_old": plan.value / old - 1,
            "gap_comb": plan.value / comb - 1, "gap_lp_self": plan.value / lp_self - 1, "lp_self_s": lp_self_s,
            "gap_lp_plain": plan.value / lp_plain - 1, "lp_s": lp_s,
            "bound_now/comb": plan.lower_bound / comb}


def harbour() -> str:
    """The harbour map's plan line: its gap."""
    from mavsurv.planning.patrol import plan_loop
    from mavsurv.survey.survey_map import SurveyMap

    smap = SurveyMap.from_yaml(Path(__file__).resolve().parents[1] / "missions" / "harbour-patrol-12x12.yaml")
    p = plan_loop(smap)
    return f"harbour-patrol-12x12: {p.value:.2f} s by {p.solver}, bound {p.lower_bound:.2f} s, gap {100 * p.gap:.2f} %"


def main() -> None:
    """Command line (see the module text)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", type=int, default=None, help="maps per size (default 5, 5, 3)")
    a = ap.parse_args()
    print(f"{os.cpu_count()} cores; load average at start {_load()}", flush=True)
    print(harbour(), flush=True)
    rows: list[dict[str, Any]] = []
    for n, k in SIZES:
        for seed in range(a.maps or (3 if k >= 100 else 5)):
            r = one_map(n, k, seed)
            rows.append(r)
            print({key: (round(v, 4) if isinstance(v, float) else v) for key, v in r.items()}, f"load {_load()}",
                  flush=True)
    print(f"\n(load average at the end {_load()})\n")
    print("| map | maps | default / heuristic: mean | worst | default labels | plan s (max) | learner / "
          "restarts at equal time (mean, worst) | / random decisions | / prior sweep | learned trial best "
          "| gap before | gap now (mean, worst) | gap LP (mean) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = []
    for n, k in SIZES:
        rs = [r for r in rows if r["map"] == f"{n}x{n}, {k}"]
        if not rs:
            continue

        def mm(key: str, rs: list[dict[str, Any]] = rs) -> tuple[float, float]:
            return statistics.mean(r[key] for r in rs), max(r[key] for r in rs)

        d, g, go = mm("default/heur"), mm("gap"), mm("gap_old")
        print(f"| {n}x{n}, {k} | {len(rs)} | {d[0]:.4f} | {d[1]:.4f} | {', '.join(sorted({r['solver'] for r in rs}))} "
              f"| {max(r['plan_s'] for r in rs):.1f} | {mm('vs_restarts')[0]:.4f}, {mm('vs_restarts')[1]:.4f} "
              f"| {mm('vs_random')[0]:.4f}, {mm('vs_random')[1]:.4f} | {mm('vs_sweep')[0]:.4f}, "
              f"{mm('vs_sweep')[1]:.4f} | {sum(r['learned'] for r in rs)}/{len(rs)} "
              f"| {100 * go[0]:.1f} % | {100 * g[0]:.1f} %, {100 * g[1]:.1f} % "
              f"| {100 * statistics.mean(r['gap_lp_self'] for r in rs):.1f} % |")
        lines.append(f"| {n}x{n}, {k} | {len(rs)} | {100 * go[0]:.1f} % | {_mw(rs, 'gap_comb')} "
                     f"| {_mw(rs, 'gap_lp_self')} | {_mw(rs, 'gap_lp_plain')} | {_mw(rs, 'gap')} "
                     f"| {min(r['gap'] for r in rs) * 100:.1f} % | {sum(r['gap'] <= 0.10 for r in rs)}/{len(rs)} "
                     f"| {statistics.mean(r['bound_now/comb'] for r in rs):.3f} | {max(r['lp_s'] for r in rs):.2f} |")
    print("\nCertificates (gap = value / bound - 1 of the default plan's loop; mean, worst):\n")
    print("| map | maps | bound before issue 18 | combinatorial (before this change) | LP with out-and-back legs "
          "| LP without | plan's bound now (LP with shuttles) | best map now | maps <= 10 % | bound now / before "
          "| LP s (max) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(lines))


def _mw(rs: list[dict[str, Any]], key: str) -> str:
    vals = [r[key] for r in rs if r[key] == r[key]]
    return f"{100 * statistics.mean(vals):.1f} %, {100 * max(vals):.1f} %" if vals else "—"


if __name__ == "__main__":
    main()
