"""Benchmark of the tour/patrol planners: the RL learners against non-learning baselines at equal wall time.

Issue 18 items 2, 4, 6 and 7.  Every figure is a ratio to a peer measured in the
same run on the same map (seeded random maps with no-fly blocks,
``mavsurv.survey.random_maps.random_patrol_map``).

* **Tours at equal time** — each map is first planned by the tour learner
  (:mod:`mavsurv.planning.patrol.learner`, default budget, 2-opt/Or-opt polish);
  its wall time ``T`` is then the budget of random-restart 2-opt/Or-opt and of
  OR-Tools (whole seconds, at least 1).  LKH-3 (``elkai``, 10 runs up to 50 targets, 3 above), nearest
  neighbour + polish and Held–Karp (≤ 16 targets) run once, in their own time
  (less than ``T`` on every map measured).  Only the solver is timed (the leg
  matrix is built before), in a fresh subprocess per run so that RSS
  (``ru_maxrss``) does not mix.
* **Quality against time** (``--plot``) — on one 40- and one 200-target map, each
  planner at several budgets; ``value / best value of the run`` against seconds.
* **Patrol** — weighted maps of 5 to 40 targets: the exhaustive search (≤ 6), the
  patrol learner (≤ 8) and tour + pass insertion; each row gives value / best and
  the gap to the certified lower bound (valid over every loop).
* **1-tree against Held–Karp** (``--only onetree``): the tour bound's ratio to the optimum.
* **The default at 200 targets** — ``plan_loop`` as ``mavsurv plan`` runs it:
  whole-plan wall time, RSS, the solver it names, value / LKH-3, gap to the 1-tree.

    python3 benchmarks/bench_patrol.py                    # everything (~15 min on 2 busy cores)
    python3 benchmarks/bench_patrol.py --quick            # 2 seeds, fewer budgets
    python3 benchmarks/bench_patrol.py --plot docs/figures/patrol-quality-vs-time.png
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from typing import Any

TOUR_MAPS = [(50, 16), (100, 40), (100, 200)]
PATROL_MAPS = [(12, 5), (20, 7), (20, 8), (50, 20), (100, 40)]


def _map(spec: dict[str, Any]) -> Any:
    from mavsurv.survey.random_maps import random_patrol_map

    n = spec["rows"]
    return random_patrol_map(spec["seed"], rows=n, cols=n, n_targets=spec["k"], n_blocks=max(2, n // 5),
                             max_block=max(2, n // 8), objective=spec["objective"],
                             weighted=spec["objective"] == "patrol")


def _tour_cost(smap: Any) -> Any:
    from mavsurv.planning.patrol.graph import MoveGraph

    k = smap.n_targets
    return MoveGraph.build(smap).terminal_distances()[:k, :k]


def _solve(planner: str, cost: Any, seed: int, budget_s: float | None, runs: int | None) -> tuple[float, Any]:
    """Run one tour planner on ``cost``; (length, extra) — extra = the learner's unpolished length."""
    from mavsurv.planning.patrol import baselines
    from mavsurv.planning.patrol.heldkarp import held_karp
    from mavsurv.planning.patrol.learner import TourLearnerParams, learn_tour
    from mavsurv.planning.patrol.ortools_tour import ortools_tour

    if planner in ("learner", "learner-nopolish"):
        p = TourLearnerParams(polish_top=0 if planner == "learner-nopolish" else None)
        if budget_s is not None:
            p = TourLearnerParams(time_limit_s=budget_s, max_trials=10**9, polish_time_s=budget_s)
        res = learn_tour(cost, seed, p)
        return res.length, res.learned_length
    if planner == "restarts":
        return baselines.restarts_polish(cost, seed, time_limit_s=budget_s or 1.0).length, None
    if planner == "ortools":
        return ortools_tour(cost, budget_s or 1.0, seed).length, None
    if planner == "lkh":
        return baselines.lkh_tour(cost, runs).length, None
    if planner == "nn":
        return baselines.nn_polish(cost).length, None
    if planner == "heldkarp":
        return held_karp(cost).length, None
    raise ValueError(planner)


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """One measurement in this process (see the module text)."""
    smap = _map(spec)
    if spec["kind"] == "tour":
        cost = _tour_cost(smap)
        c0 = time.process_time()
        t0 = time.perf_counter()
        value, extra = _solve(spec["planner"], cost, spec["seed"], spec.get("budget_s"), spec.get("runs"))
        wall = time.perf_counter() - t0
        out: dict[str, Any] = {"value": value, "learned": extra}
    else:
        from mavsurv.planning.patrol import plan_loop

        c0 = time.process_time()
        t0 = time.perf_counter()
        kw = {"patrol_solver": spec["planner"]} if spec["objective"] == "patrol" else {}
        if spec.get("method"):
            kw = {"method": spec["method"]}
        lp = plan_loop(smap, seed=spec["seed"], **kw)
        wall = time.perf_counter() - t0
        out = {"value": lp.value, "lower_bound": lp.lower_bound, "solver": lp.solver,
               "optimality": lp.optimality, "trials": lp.stats.get("trials")}
    cpu = time.process_time() - c0  # CPU seconds of this process, all threads: less sensitive to the load
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {**spec, **out, "time_s": wall, "cpu_s": cpu, "rss_mb": rss_mb}


def sub(spec: dict[str, Any]) -> dict[str, Any]:
    """``run_one`` in a fresh interpreter (its own RSS)."""
    out = subprocess.run([sys.executable, __file__, "--one", json.dumps(spec)], capture_output=True, text=True,
                         check=True, timeout=1800)
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def tours_equal_time(seeds: int) -> list[str]:
    """The equal-time tables (one per map size)."""
    lines: list[str] = []
    for n, k in TOUR_MAPS:
        runs: dict[str, list[dict[str, Any]]] = {}
        for seed in range(seeds):
            base = {"kind": "tour", "objective": "tour", "rows": n, "k": k, "seed": seed}
            learner = sub({**base, "planner": "learner"})
            budget = learner["time_s"]
            got = {"learner": learner, "learner-nopolish": sub({**base, "planner": "learner-nopolish"}),
                   "restarts": sub({**base, "planner": "restarts", "budget_s": budget}),
                   "ortools": sub({**base, "planner": "ortools", "budget_s": budget}),
                   "lkh": sub({**base, "planner": "lkh"}), "nn": sub({**base, "planner": "nn"})}
            if k <= 16:
                got["heldkarp"] = sub({**base, "planner": "heldkarp"})
            for name, r in got.items():
                runs.setdefault(name, []).append(r)
        best = [min(runs[p][s]["value"] for p in runs) for s in range(seeds)]
        lines.append(f"\n**tour {n}x{n}, {k} targets** ({seeds} maps; load average {_load()})\n")
        lines.append("| planner | value / best of the run (mean) | (worst) | learner / this (mean) | (worst) "
                     "| mean time s | max RSS MB |\n|---|---|---|---|---|---|---|")
        for name, rs in runs.items():
            ratio = [r["value"] / b for r, b in zip(rs, best, strict=True)]
            vs = [lr["value"] / r["value"] for lr, r in zip(runs["learner"], rs, strict=True)]
            label = {"learner": "learner + polish (RL)", "learner-nopolish": "learner alone (RL, no polish)",
                     "restarts": "random restarts + polish, learner's time", "ortools": "OR-Tools GLS, learner's time",
                     "lkh": "LKH-3 (elkai, default runs)", "nn": "nearest neighbour + polish",
                     "heldkarp": "Held–Karp (exact)"}[name]
            lines.append(f"| {label} | {statistics.mean(ratio):.4f} | {max(ratio):.4f} | {statistics.mean(vs):.4f} "
                         f"| {max(vs):.4f} | {statistics.mean(r['time_s'] for r in rs):.2f} "
                         f"| {max(r['rss_mb'] for r in rs):.0f} |")
        print("\n".join(lines[-(len(runs) + 3):]), flush=True)
    return lines


def curves(quick: bool) -> dict[str, list[tuple[str, float, float]]]:
    """(planner, time s, value / best) points on one 40- and one 200-target map (seed 0)."""
    budgets = [0.5, 2.0, 8.0] if quick else [0.25, 0.5, 1.0, 2.0, 4.0, 8.0]
    out: dict[str, list[tuple[str, float, float]]] = {}
    for n, k in [(100, 40), (100, 200)]:
        base = {"kind": "tour", "objective": "tour", "rows": n, "k": k, "seed": 0}
        pts = [("learner", sub({**base, "planner": "learner", "budget_s": b})) for b in budgets]
        pts += [("learner (default budget)", sub({**base, "planner": "learner"}))]
        pts += [("restarts + polish", sub({**base, "planner": "restarts", "budget_s": b})) for b in budgets]
        pts += [("OR-Tools", sub({**base, "planner": "ortools", "budget_s": b})) for b in budgets if b >= 1]
        pts += [("LKH-3", sub({**base, "planner": "lkh", "runs": r})) for r in (1, 2, 5, 10, 20)]
        pts += [("nearest neighbour + polish", sub({**base, "planner": "nn"}))]
        best = min(r["value"] for _, r in pts)
        out[f"{n}x{n}, {k} targets"] = [(name, r["time_s"], r["value"] / best) for name, r in pts]
        print(f"curve {n}x{n}/{k}: " + ", ".join(f"{nm} {t:.2f}s {v:.4f}" for nm, t, v in out[f"{n}x{n}, {k} targets"]),
              flush=True)
    return out


def plot(points: dict[str, list[tuple[str, float, float]]], path: str) -> None:
    """Quality against time, one panel per map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(1, len(points), figsize=(11, 4.2))
    styles = {"learner": "o-", "learner (default budget)": "*", "restarts + polish": "s--", "OR-Tools": "^-.",
              "LKH-3": "d-", "nearest neighbour + polish": "x"}
    for ax, (title, pts) in zip(axes, points.items(), strict=True):
        for name, style in styles.items():
            sel = sorted((t, v) for nm, t, v in pts if nm == name)
            if sel:
                ax.plot([t for t, _ in sel], [v for _, v in sel], style, label=name, ms=8 if "*" in style else 5)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels overlap on a short log range
        ax.set_xlabel("wall time of the solver (s)")
        ax.set_ylabel("tour length / best of the run")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"tour quality against time (benchmarks/bench_patrol.py; load average {_load()} on "
                 f"{os.cpu_count()} cores)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def patrols(seeds: int) -> list[str]:
    """Patrol planners and certificates on weighted maps."""
    lines = ["\n**patrol, weighted targets (1–3)**" f" (load average {_load()})\n",
             "| map | planner | value / best (mean) | (worst) | gap to bound (mean) | (worst) | mean time s "
             "| solver labels |", "|---|---|---|---|---|---|---|---|"]
    for n, k in PATROL_MAPS:
        planners = [p for p, limit in (("exact", 6), ("learner", 8), ("insertion", 10**9)) if k <= limit]
        runs = {p: [sub({"kind": "patrol", "objective": "patrol", "rows": n, "k": k, "seed": s, "planner": p})
                    for s in range(seeds)] for p in planners}
        best = [min(runs[p][s]["value"] for p in planners) for s in range(seeds)]
        for p, rs in runs.items():
            ratio = [r["value"] / b for r, b in zip(rs, best, strict=True)]
            gaps = [r["value"] / r["lower_bound"] - 1 for r in rs]
            lines.append(f"| {n}x{n}, {k} | {p} | {statistics.mean(ratio):.4f} | {max(ratio):.4f} | "
                         f"{100 * statistics.mean(gaps):.1f} % | {100 * max(gaps):.1f} % | "
                         f"{statistics.mean(r['time_s'] for r in rs):.2f} | {', '.join(sorted({r['solver'] for r in rs}))} |")
            print(lines[-1], flush=True)
    return lines


def default_200(seeds: int) -> list[str]:
    """``plan_loop`` as the CLI runs it, on 100x100 maps with 200 targets, against LKH-3 measured alone."""
    lines = [f"\n**default tour plan, 100x100, 200 targets** (load average {_load()})\n",
             "| seed | solver | plan wall time s (graph, solver, 1-tree bound) | plan CPU s | RSS MB | value / LKH-3 "
             "| gap to 1-tree |", "|---|---|---|---|---|---|---|"]
    for seed in range(seeds):
        spec = {"kind": "plan", "objective": "tour", "rows": 100, "k": 200, "seed": seed}
        r = sub(spec)
        lkh = sub({**spec, "kind": "tour", "planner": "lkh"})
        lines.append(f"| {seed} | {r['solver']} | {r['time_s']:.1f} | {r['cpu_s']:.1f} | {r['rss_mb']:.0f} | "
                     f"{r['value'] / lkh['value']:.4f} | {100 * (r['value'] / r['lower_bound'] - 1):.2f} % |")
        print(lines[-1], flush=True)
    return lines


def one_tree_vs_held_karp(seeds: int = 20) -> list[str]:
    """The 1-tree bound over Held–Karp's optimum on random maps of 8, 12 and 16 targets (300 and 3000 steps)."""
    from mavsurv.planning.patrol.bounds import one_tree_bound
    from mavsurv.planning.patrol.heldkarp import held_karp

    ratios: list[tuple[float, float]] = []
    for seed in range(seeds):
        for n, k in ((20, 8), (30, 12), (50, 16)):
            cost = _tour_cost(_map({"objective": "tour", "rows": n, "k": k, "seed": seed}))
            hk = held_karp(cost).length
            ratios.append((one_tree_bound(cost, hk) / hk, one_tree_bound(cost, hk, iterations=3000) / hk))
    within = sum(r >= 0.99 for r, _ in ratios)
    line = (f"1-tree / Held-Karp on {len(ratios)} maps (8, 12, 16 targets): within 1 % on {within}, worst "
            f"{min(r for r, _ in ratios):.4f} (300 steps), {min(r for _, r in ratios):.4f} (3000 steps), "
            f"mean {statistics.mean(r for r, _ in ratios):.4f}")
    print(line, flush=True)
    return [line]


def main() -> None:
    """Command line (see the module text)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plot", default=None)
    ap.add_argument("--only", choices=["tours", "curves", "patrol", "default", "onetree"], default=None)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(run_one(json.loads(a.one))))
        return
    seeds = 2 if a.quick else 3
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, python "
          f"{platform.python_version()}; seeds {seeds}; load average at start {_load()}", flush=True)
    lines: list[str] = []
    if a.only in (None, "tours"):
        lines += tours_equal_time(seeds)
    if a.only in (None, "patrol"):
        lines += patrols(seeds)
    if a.only in (None, "default"):
        lines += default_200(seeds)
    if a.only in (None, "onetree"):
        lines += one_tree_vs_held_karp()
    if a.only in (None, "curves") and a.plot:
        plot(curves(a.quick), a.plot)
    print("\n".join(lines))
    print(f"load average at the end {_load()}")


if __name__ == "__main__":
    main()
