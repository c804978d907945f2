"""Whose fault is the patrol gap: the loop's or the bound's? (issue 18 item 4).

Two probes, on seeded weighted maps (``random_patrol_map(..., weighted=True,
max_weight=5)``, weights 1–5, as ``bench_patrol_passes.py``):

* **small maps, exact**: 4 and 5 targets on 20×20 cells (at 6 the search did not finish in 120 s).  The exhaustive patrol search
  (``exact_patrol``, branch and bound over every cyclic visit sequence of up to ``2K``
  passes; what the default plan runs there) gives the optimum within ``2K`` passes; its
  gap to each lower bound is then the bound's alone (up to what more passes could gain).
* **20 and 40 targets, a long local search**: simulated annealing over visit sequences
  (insert, remove, move a pass, reverse a segment; model values; compiled with numba),
  3 restarts from the default plan's loop.  A diagnostic probe only, not a planner: if it
  finds little below the default loop, the loop is at least locally tight and the gap
  is mostly the bound's (not a proof: the optimum may lie elsewhere).

    python3 benchmarks/bench_patrol_gap.py              # 8 small maps per size, 5 maps of 20 and 3 of 40 targets
    python3 benchmarks/bench_patrol_gap.py --maps 2
    python3 benchmarks/bench_patrol_gap.py --rounds   # only: the LP at 4 and 12 cut rounds on 100-target maps
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from typing import Any

import numpy as np
from numba import njit


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


@njit(cache=True)
def _val(seq: Any, m: int, cost: Any, w: Any, k: int) -> float:  # pragma: no cover - compiled
    """Worst weighted lag plus a small soft-max term (so the search sees targets near the worst)."""
    first = np.full(k, -1.0)
    last = np.full(k, -1.0)
    lag = np.zeros(k)
    t = 0.0
    for q in range(m):
        i = seq[q]
        if first[i] < 0:
            first[i] = t
        elif t - last[i] > lag[i]:
            lag[i] = t - last[i]
        last[i] = t
        t += cost[i, seq[(q + 1) % m]]
    best = 0.0
    s = 0.0
    for i in range(k):
        if first[i] < 0:
            return 1e18
        lag[i] = max(lag[i], t - last[i] + first[i])
        s += (w[i] * lag[i] / 1000.0) ** 8
        best = max(best, w[i] * lag[i])
    return best + 1e-3 * 1000.0 * s ** 0.125


@njit(cache=True)
def _anneal(seq0: Any, cost: Any, w: Any, k: int, iters: int, temp0: float, seed: int) -> Any:  # pragma: no cover
    np.random.seed(seed)
    cap = 8 * k
    cur = np.empty(cap, np.int64)
    m = len(seq0)
    cur[:m] = seq0
    cv = _val(cur, m, cost, w, k)
    best = cur.copy()
    bm, bv = m, cv
    cand = np.empty(cap, np.int64)
    tmp = np.empty(cap, np.int64)
    for it in range(iters):
        temp = temp0 * (1.0 - it / iters) + 1e-9
        mv = np.random.randint(4)
        cm = m
        if mv == 0 and m < cap - 1:  # insert a pass
            x, p = np.random.randint(k), np.random.randint(m + 1)
            cand[:p] = cur[:p]
            cand[p] = x
            cand[p + 1:m + 1] = cur[p:m]
            cm = m + 1
        elif mv == 1 and m > k:  # remove a pass
            p = np.random.randint(m)
            cand[:p] = cur[:p]
            cand[p:m - 1] = cur[p + 1:m]
            cm = m - 1
        elif mv == 2:  # move a pass
            p = np.random.randint(m)
            x = cur[p]
            tmp[:p] = cur[:p]
            tmp[p:m - 1] = cur[p + 1:m]
            q = np.random.randint(m)
            cand[:q] = tmp[:q]
            cand[q] = x
            cand[q + 1:m] = tmp[q:m - 1]
        else:  # reverse a segment
            a, b = np.random.randint(m), np.random.randint(m)
            if a > b:
                a, b = b, a
            cand[:m] = cur[:m]
            cand[a:b + 1] = cur[a:b + 1][::-1]
        ok = True
        for q in range(cm):
            if cand[q] == cand[(q + 1) % cm]:
                ok = False
        if not ok:
            continue
        v = _val(cand, cm, cost, w, k)
        if v <= cv or np.random.random() < math.exp(-(v - cv) / temp):
            cur[:cm] = cand[:cm]
            m, cv = cm, v
            if v < bv:
                bv, bm = v, m
                best[:m] = cur[:m]
    return best[:bm].copy()


def _legs(smap: Any) -> tuple[Any, Any, Any]:
    from mavsurv.planning.patrol.graph import MoveGraph

    k = smap.n_targets
    cost = MoveGraph.build(smap, hold_m=25.0).terminal_distances()[:k, :k] / 5.0
    w = np.array([t.weight for t in smap.targets], dtype=float)
    return cost, w, np.full(k, 2.0 * smap.grid.cell_size_m / 5.0 + 5.0)


def _map(n: int, k: int, seed: int) -> Any:
    from mavsurv.survey.random_maps import random_patrol_map

    return random_patrol_map(seed, rows=n, cols=n, n_targets=k, n_blocks=max(2, n // 5), max_block=max(2, n // 8),
                             objective="patrol", weighted=True, max_weight=5)


def small(k: int, seed: int) -> dict[str, Any]:
    """Exact loop (within 2K passes) against each bound on one small map."""
    from mavsurv.planning.patrol.bounds import patrol_bound
    from mavsurv.planning.patrol.exact_patrol import exact_patrol
    from mavsurv.planning.patrol.heldkarp import held_karp
    from mavsurv.planning.patrol.lp_bound import plan_rounds, rate_lp_bound
    from mavsurv.planning.patrol.patrol_learner import model_for

    cost, w, ret = _legs(_map(20, k, seed))
    hk = held_karp(cost)
    comb = patrol_bound(cost, w, ret, hk.length, hk.length)
    lp = rate_lp_bound(cost, w, ret, floor=comb, rounds=plan_rounds(k))
    t0 = time.perf_counter()
    ex = exact_patrol(model_for(cost, w, ret, comb, 2 * k), tuple(hk.order), 120.0)
    return {"k": k, "seed": seed, "exact": ex.value, "complete": ex.complete, "exact_s": time.perf_counter() - t0,
            "gap_comb": ex.value / comb - 1, "gap_lp": ex.value / lp - 1, "gap_now": ex.value / max(comb, lp) - 1}


def probe(n: int, k: int, seed: int, iters: int) -> dict[str, Any]:
    """The default plan's loop against 3 annealing restarts from it (model values)."""
    from mavsurv.planning.patrol.baselines import lkh_tour
    from mavsurv.planning.patrol.bounds import one_tree_bound, patrol_bound
    from mavsurv.planning.patrol.loop import sequence_length
    from mavsurv.planning.patrol.lp_bound import plan_rounds, rate_lp_bound
    from mavsurv.planning.patrol.pass_learner import learn_passes, seq_value

    cost, w, ret = _legs(_map(n, k, seed))
    tour = list(lkh_tour(cost).order)
    length = sequence_length(tour, cost)
    comb = patrol_bound(cost, w, ret, one_tree_bound(cost, length), length)
    bound = max(comb, rate_lp_bound(cost, w, ret, floor=comb, rounds=plan_rounds(k)))
    learned = learn_passes(cost, w, tour, seed)
    t0 = time.perf_counter()
    found = min(seq_value(list(_anneal(np.asarray(learned.seq, np.int64), cost, w, k, iters, 0.02 * learned.value,
                                       10 * seed + r)), cost, w) for r in range(3))
    best = min(found, learned.value)
    return {"map": f"{n}x{n}, {k}", "seed": seed, "loop": learned.value, "annealed/loop": best / learned.value,
            "anneal_s": time.perf_counter() - t0, "gap": learned.value / bound - 1, "gap_annealed": best / bound - 1}


def rounds_check(maps: int) -> None:
    """The plan's LP on 100-target maps at 4 and at 12 cut rounds: bound and time (``lp_bound.plan_rounds``)."""
    from mavsurv.planning.patrol.baselines import lkh_tour
    from mavsurv.planning.patrol.bounds import one_tree_bound, patrol_bound
    from mavsurv.planning.patrol.loop import sequence_length
    from mavsurv.planning.patrol.lp_bound import rate_lp_bound

    for seed in range(maps):
        cost, w, ret = _legs(_map(100, 100, seed))
        length = sequence_length(list(lkh_tour(cost).order), cost)
        comb = patrol_bound(cost, w, ret, one_tree_bound(cost, length), length)
        out = []
        for r in (4, 12):
            t0 = time.perf_counter()
            out.append((rate_lp_bound(cost, w, ret, floor=comb, rounds=r), time.perf_counter() - t0))
        print(f"100x100, 100, seed {seed}: 4 rounds {out[0][0]:.1f} s in {out[0][1]:.2f} s, 12 rounds "
              f"{out[1][0]:.1f} s in {out[1][1]:.2f} s (4 / 12: bound {out[0][0] / out[1][0]:.4f}, "
              f"time {out[0][1] / out[1][1]:.2f}), load {_load()}", flush=True)


def main() -> None:
    """Command line (see the module text)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", type=int, default=None, help="maps per size (default 8 small, 5 and 3 large)")
    ap.add_argument("--iters", type=int, default=2_000_000, help="annealing steps per restart")
    ap.add_argument("--rounds", action="store_true", help="only the cut-rounds check at 100 targets")
    a = ap.parse_args()
    print(f"{os.cpu_count()} cores; load average at start {_load()}", flush=True)
    if a.rounds:
        rounds_check(a.maps or 3)
        return
    rows = []
    for k in (4, 5):
        for seed in range(a.maps or 8):
            r = small(k, seed)
            rows.append(r)
            print({key: (round(v, 4) if isinstance(v, float) else v) for key, v in r.items()}, flush=True)
    print("\n| targets | maps | exact complete | gap of the exact loop to: combinatorial bound (mean, worst) "
          "| the LP | the plan's bound now |")
    print("|---|---|---|---|---|---|")
    for k in (4, 5):
        rs = [r for r in rows if r["k"] == k]
        cell = [f"{100 * statistics.mean(r[g] for r in rs):.1f} %, {100 * max(r[g] for r in rs):.1f} %"
                for g in ("gap_comb", "gap_lp", "gap_now")]
        print(f"| {k} | {len(rs)} | {sum(r['complete'] for r in rs)}/{len(rs)} | {' | '.join(cell)} |")
    big = []
    for n, k, maps in ((50, 20, 5), (100, 40, 3)):
        for seed in range(a.maps or maps):
            r = probe(n, k, seed, a.iters)
            big.append(r)
            print({key: (round(v, 4) if isinstance(v, float) else v) for key, v in r.items()}, f"load {_load()}",
                  flush=True)
    print("\n| map | maps | annealed / default loop (mean, best) | gap of the default loop (mean) "
          "| gap of the annealed loop (mean) |")
    print("|---|---|---|---|---|")
    for key in dict.fromkeys(r["map"] for r in big):
        rs = [r for r in big if r["map"] == key]
        print(f"| {key} | {len(rs)} | {statistics.mean(r['annealed/loop'] for r in rs):.4f}, "
              f"{min(r['annealed/loop'] for r in rs):.4f} | {100 * statistics.mean(r['gap'] for r in rs):.1f} % "
              f"| {100 * statistics.mean(r['gap_annealed'] for r in rs):.1f} % |")
    print(f"\n(load average at the end {_load()})")


if __name__ == "__main__":
    main()
