"""Measured effect of route smoothing (docs/paper-decisions.md, "Route tie-breaking for flight").

Plans every bundled map (missions/*.yaml) and ``--random`` seeded random maps
(mavsurv.survey.random_maps, half 6x6 with 3 targets, half 10x10 with 5) with
each method and ``--seeds`` seeds, once with ``smooth=False`` and once with
``smooth=True``, and prints a Markdown table of the mean flown metres and
direction changes before and after.  Stops with an error if any smoothed route
earns a different reward or reaches a target at a different action index.

    python benchmarks/smoothing.py [--seeds 3] [--random 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from mavsurv.planning.mdp import PatrolMDP
from mavsurv.planning.planner import METHODS, plan
from mavsurv.planning.smoothing import cells_to_actions, count_turns, length_cells
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[1]


def maps(n_random: int) -> list[tuple[str, SurveyMap]]:
    """(group, map) for the bundled maps and ``n_random`` random ones."""
    out = [("bundled", SurveyMap.from_yaml(p)) for p in sorted((ROOT / "missions").glob("*.yaml"))]
    for i in range(n_random):
        if i % 2 == 0:
            out.append(("random", random_map(6000 + i)))
        else:
            out.append(("random", random_map(6000 + i, rows=10, cols=10, n_targets=5, max_no_fly=8,
                                             horizon=40)))
    return out


def _events(m: SurveyMap, cells: tuple[tuple[int, int], ...]) -> list[tuple[int, tuple[int, int]]]:
    seen: set[tuple[int, int]] = set()
    ev = []
    for k, c in enumerate(cells):
        if (c in m.target_cells and c not in seen) or c == m.end:
            ev.append((k, c))
            seen.add(c)
    return ev


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds per method and map")
    ap.add_argument("--random", type=int, default=20, help="number of random maps")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows: dict[tuple[str, str], list[tuple[float, float, int, int]]] = {}
    n_routes = n_changed = 0
    for group, m in maps(args.random):
        mdp = PatrolMDP.from_map(m)
        for method in METHODS:
            for seed in range(1 if method == "exact" else args.seeds):
                raw = plan(m, method=method, seed=seed, smooth=False).route
                smo = plan(m, method=method, seed=seed, smooth=True).route
                r_raw = mdp.evaluate_actions(list(cells_to_actions(m, raw.cells)))
                r_smo = mdp.evaluate_actions(list(cells_to_actions(m, smo.cells)))
                if r_raw != r_smo or smo.reward != raw.reward or _events(m, raw.cells) != _events(m, smo.cells):
                    print(f"reward changed on {m.name} {method} seed {seed}: {r_raw} -> {r_smo}", file=sys.stderr)
                    return 1
                size = m.grid.cell_size_m
                rows.setdefault((group, method), []).append(
                    (length_cells(raw.cells) * size, length_cells(smo.cells) * size,
                     count_turns(raw.cells), count_turns(smo.cells)))
                n_routes += 1
                n_changed += raw.cells != smo.cells
    print("| Maps | Method | Routes | Metres before | Metres after | Change | Turns before | Turns after |")
    print("|---|---|---|---|---|---|---|---|")
    for group in ("bundled", "random"):
        for method in METHODS:
            a = np.array(rows[(group, method)], dtype=np.float64)
            mb, ma, tb, ta = a.mean(axis=0)
            print(f"| {group} | {method} | {len(a)} | {mb:.1f} | {ma:.1f} | {(ma / mb - 1) * 100:+.1f} % "
                  f"| {tb:.2f} | {ta:.2f} |")
    print(f"\n{n_routes} routes, {n_changed} changed by smoothing, reward and target action indices "
          f"unchanged in all; {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
