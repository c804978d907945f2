"""Benchmark of the tour/patrol planners (issue 9): RL against Held–Karp, OR-Tools and the exact patrol search.

Every run is a fresh subprocess (``--one``) that plans one seeded random map with
no-fly blocks (``mavsurv.survey.random_maps.random_patrol_map``) and reports its
objective value, lower bound, states touched, wall time and peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of that subprocess, so the
figures do not mix).  Figures are printed as ratios to the baseline measured on
the same map in the same run.

    python3 benchmarks/bench_patrol.py                 # everything (~10 min on 2 busy cores)
    python3 benchmarks/bench_patrol.py --quick         # fewer seeds, OR-Tools 10 s
    python3 benchmarks/bench_patrol.py --plot docs/figures/patrol-scaling.png

Sections: the three targets of issue 9 (tour 50x50/16 vs Held–Karp; tour 100x100/40
vs OR-Tools 60 s; patrol 12x12/5 weighted vs exact search), ablations of the
learner (polishing off, exploration ε), and the scaling table (grid size, target count).
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import subprocess
import sys
import time
from typing import Any


def _map(spec: dict[str, Any]) -> Any:
    from mavsurv.survey.random_maps import random_patrol_map

    n = spec["rows"]
    return random_patrol_map(spec["seed"], rows=n, cols=n, n_targets=spec["k"], n_blocks=max(2, n // 5),
                             max_block=max(2, n // 8), objective=spec["objective"],
                             weighted=spec["objective"] == "patrol")


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """Plan one map as ``spec`` says (in this process) and return the figures."""
    from mavsurv.planning.patrol import plan as plan_mod
    from mavsurv.planning.patrol import plan_loop

    smap = _map(spec)
    kw: dict[str, Any] = {}
    if spec.get("time_limit_s") is not None:
        kw["time_limit_s"] = spec["time_limit_s"]
    if spec.get("epsilon") is not None:  # ablation: the learner's exploration
        import dataclasses

        from mavsurv.planning.patrol import learner

        base = learner.TourLearnerParams()
        orig = plan_mod.TourLearnerParams

        def patched(**over: Any) -> Any:
            return dataclasses.replace(base, **over, epsilon=spec["epsilon"])

        plan_mod.TourLearnerParams = patched  # type: ignore[misc,assignment]
        del orig
    t0 = time.perf_counter()
    lp = plan_loop(smap, method=spec["method"], seed=spec["seed"], polish=spec.get("polish", True), **kw)
    wall = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    st = lp.stats
    states = st.get("states", st.get("nodes"))
    return {**spec, "value": lp.value, "lower_bound": lp.lower_bound, "solver": lp.solver, "time_s": wall,
            "rss_mb": rss_mb, "states": states, "learned": st.get("learned_length_m", st.get("learned_value_s")),
            "trials": st.get("trials")}


def sub(spec: dict[str, Any]) -> dict[str, Any]:
    """``run_one`` in a fresh interpreter (its own RSS)."""
    out = subprocess.run([sys.executable, __file__, "--one", json.dumps(spec)], capture_output=True, text=True,
                         check=True, timeout=900)
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def _row(label: str, runs: list[dict[str, Any]], base: list[dict[str, Any]]) -> str:
    ratios = [r["value"] / b["value"] for r, b in zip(runs, base, strict=True)]
    learned = [r["learned"] / b["value"] for r, b in zip(runs, base, strict=True) if r.get("learned")]
    gaps = [r["value"] / r["lower_bound"] - 1 for r in runs]
    return (f"| {label} | {len(runs)} | {statistics.mean(ratios):.4f} | {max(ratios):.4f} | "
            f"{(f'{max(learned):.4f}' if learned else '–')} | {100 * max(gaps):.2f} % | "
            f"{max(r['time_s'] for r in runs):.1f} | {max(r['rss_mb'] for r in runs):.0f} | "
            f"{max((r['states'] or 0) for r in runs):,} |")


HEAD = ("| planner | maps | value / baseline (mean) | (worst) | learner alone, worst | worst gap to bound | "
        "max time s | max RSS MB | max states |\n|---|---|---|---|---|---|---|---|---|")


def targets(seeds: int, ortools_s: float) -> list[str]:
    """The issue's three figures plus ablations."""
    lines: list[str] = []
    cases = [
        ("tour 50x50, 16 targets", {"objective": "tour", "rows": 50, "k": 16}, {"method": "exact"}, "Held–Karp"),
        ("tour 100x100, 40 targets", {"objective": "tour", "rows": 100, "k": 40},
         {"method": "exact", "time_limit_s": ortools_s}, f"OR-Tools GLS {ortools_s:g} s"),
        ("patrol 12x12, 5 weighted targets", {"objective": "patrol", "rows": 12, "k": 5}, {"method": "exact"},
         "exact search"),
    ]
    for title, base_spec, bl_spec, bl_name in cases:
        specs = [{**base_spec, "seed": s} for s in range(seeds)]
        base = [sub({**s, **bl_spec}) for s in specs]
        lines.append(f"\n**{title}** (baseline: {bl_name})\n\n{HEAD}")
        lines.append(_row(f"baseline: {bl_name}", base, base))
        rl = [sub({**s, "method": "improved"}) for s in specs]
        lines.append(_row("RL (default)", rl, base))
        if base_spec["objective"] == "tour":
            lines.append(_row("RL, no polishing", [sub({**s, "method": "improved", "polish": False}) for s in specs],
                              base))
            for eps in (0.0, 0.2):
                lines.append(_row(f"RL, ε = {eps}", [sub({**s, "method": "improved", "epsilon": eps})
                                                     for s in specs], base))
        if base_spec["objective"] == "patrol":
            trials = [r["trials"] for r in rl if r.get("trials") is not None]
            if trials:
                lines.append(f"\nRL trials until the learner stopped: {min(trials):,}–{max(trials):,} "
                             f"(maps {', '.join(f'{t:,}' for t in trials)})")
        # progress on stderr: stdout is the report alone, printed once at the end (paste it as it is)
        print(f"done: {title}", file=sys.stderr, flush=True)
    return lines


def scaling(ortools_s: float) -> tuple[list[str], list[dict[str, Any]]]:
    """RL and baseline against grid size (16 targets) and target count (100x100)."""
    rows: list[dict[str, Any]] = []
    out = ["\n**Scaling** (seed 0; baseline: Held–Karp up to 16 targets, else OR-Tools "
           f"{ortools_s:g} s)\n",
           "| grid | targets | RL time s | RL RSS MB | RL states | RL / baseline | baseline time s | "
           "baseline RSS MB | baseline states |", "|---|---|---|---|---|---|---|---|---|"]
    grid = [(n, 16) for n in (25, 50, 100, 200)] + [(100, k) for k in (8, 40, 100, 200)]
    for n, k in grid:
        spec = {"objective": "tour", "rows": n, "k": k, "seed": 0}
        rl = sub({**spec, "method": "improved"})
        bl = sub({**spec, "method": "exact", "time_limit_s": ortools_s})
        rows.append({"rl": rl, "base": bl})
        out.append(f"| {n}x{n} | {k} | {rl['time_s']:.1f} | {rl['rss_mb']:.0f} | {rl['states']:,} | "
                   f"{rl['value'] / bl['value']:.4f} | {bl['time_s']:.1f} | {bl['rss_mb']:.0f} | "
                   f"{bl['states'] if bl['states'] is not None else '–'} |")
        print(out[-1], file=sys.stderr, flush=True)
    return out, rows


def plot(rows: list[dict[str, Any]], path: str) -> None:
    """Time and RSS of RL and baseline against cells (16 targets) and against targets (100x100)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    by_grid = [r for r in rows if r["rl"]["k"] == 16]
    by_k = [r for r in rows if r["rl"]["rows"] == 100]
    for ax, group, key, xlabel in ((axes[0], by_grid, lambda r: r["rl"]["rows"] ** 2, "cells (16 targets)"),
                                   (axes[1], by_k, lambda r: r["rl"]["k"], "targets (100x100 cells)")):
        sel = sorted(group, key=key)
        xs = [key(r) for r in sel]
        ax.plot(xs, [r["rl"]["time_s"] for r in sel], "o-", label="RL time (s)")
        ax.plot(xs, [r["base"]["time_s"] for r in sel], "s--", label="baseline time (s)")
        ax.plot(xs, [r["rl"]["rss_mb"] / 100 for r in sel], "^-", label="RL RSS (100 MB)")
        ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("mavsurv tour planners: time and memory (benchmarks/bench_patrol.py)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    """Command line (see the module text)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plot", default=None)
    ap.add_argument("--no-scaling", action="store_true")
    a = ap.parse_args()
    if a.one:
        print(json.dumps(run_one(json.loads(a.one))))
        return
    seeds, ortools_s = (2, 10.0) if a.quick else (3, 60.0)
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}; "
          f"seeds {seeds}, OR-Tools {ortools_s:g} s", file=sys.stderr, flush=True)
    lines = targets(seeds, ortools_s)
    if not a.no_scaling:
        more, rows = scaling(10.0)
        lines += more
        if a.plot:
            plot(rows, a.plot)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
