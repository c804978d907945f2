"""Non-learning tour baselines: LKH-3, nearest neighbour + polish, random restarts + polish.

The learner (:mod:`.learner`) is measured against these at equal wall time
(``benchmarks/bench_patrol.py``, ``docs/patrol.md``); where it does not beat the
best of them, the default planner *is* that baseline, and the plan says so.

* :func:`lkh_tour` — LKH-3 (Helsgaun's Lin–Kernighan–Helsgaun heuristic) through
  the PyPI package ``elkai``.  LKH reads integer weights: legs are given in
  millimetres (``_SCALE``); the tour's length is then summed in the float costs.
  LKH's own seed is fixed, so the same matrix gives the same tour.
* :func:`nn_polish` — nearest neighbour from target 0, then 2-opt/Or-opt
  (:func:`.polish.polish`).
* :func:`restarts_polish` — random tours (seeded ``numpy.random.Generator``),
  each polished, until a restart count or a wall-clock budget runs out.

Costs may carry a constant per leg destination (the hold of the ``patrol`` time
graph); every tour pays each destination once, so tour lengths under
``(c + cᵀ)/2`` and under ``c`` are equal and the symmetric form is given to LKH.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mavsurv.planning.patrol.loop import sequence_length
from mavsurv.planning.patrol.polish import polish

FloatArray = npt.NDArray[np.float64]
_SCALE = 1000.0  # metres (or seconds) -> integer thousandths for LKH
LKH_RUNS = 10
"""LKH-3 runs per call up to 50 targets (elkai's default)."""


def lkh_runs_for(k: int) -> int:
    """LKH-3 runs for ``k`` targets: 10 up to 50, 3 above (a run costs ~1 s at 200 targets; measured in
    ``benchmarks/bench_patrol.py``: 1, 3 and 10 runs gave the same 200-target tours).
    """
    return LKH_RUNS if k <= 50 else 3


@dataclass(frozen=True, slots=True, kw_only=True)
class TourResult:
    """A tour from a baseline.

    Args:
        order: target indices from 0 (cyclic).
        length: its cost.
        label: what produced it (``lkh``, ``nn+polish``, ``restarts+polish``).
        restarts: tours tried (1 for LKH and nearest neighbour).
    """

    order: tuple[int, ...]
    length: float
    label: str
    restarts: int = 1


def _from_zero(order: list[int]) -> tuple[int, ...]:
    k = order.index(0)
    return tuple(order[k:] + order[:k])


def lkh_tour(cost: FloatArray, runs: int | None = None) -> TourResult:
    """The LKH-3 tour of ``cost`` (K ≥ 3; smaller instances have one tour); ``runs`` None = :func:`lkh_runs_for`."""
    import elkai

    k = cost.shape[0]
    runs = lkh_runs_for(k) if runs is None else runs
    if k < 3:
        order = list(range(k))
    else:
        sym = 0.5 * (cost + cost.T)
        icost = np.rint(sym * _SCALE).astype(np.int64).tolist()
        sol = elkai.DistanceMatrix(icost).solve_tsp(runs=runs)
        order = [int(x) for x in sol[:-1]]
    tour = _from_zero(order)
    return TourResult(order=tour, length=sequence_length(tour, cost), label="lkh")


def nearest_neighbour(cost: FloatArray) -> list[int]:
    """Greedy tour from target 0: always the closest unvisited target next."""
    k = cost.shape[0]
    left = set(range(1, k))
    order = [0]
    while left:
        cur = order[-1]
        nxt = min(left, key=lambda j: (cost[cur, j], j))
        order.append(nxt)
        left.remove(nxt)
    return order


def nn_polish(cost: FloatArray) -> TourResult:
    """Nearest neighbour, then 2-opt/Or-opt."""
    tour = _from_zero(polish(nearest_neighbour(cost), cost))
    return TourResult(order=tour, length=sequence_length(tour, cost), label="nn+polish")


def restarts_polish(cost: FloatArray, seed: int, *, time_limit_s: float, max_restarts: int = 10**9) -> TourResult:
    """Random tours, each polished by 2-opt/Or-opt, the best kept, until restarts or time run out.

    At least one restart always runs, so a tiny budget still gives a tour.
    """
    rng = np.random.default_rng(seed)
    k = cost.shape[0]
    deadline = time.perf_counter() + time_limit_s
    best: tuple[int, ...] = tuple(range(k))
    best_len = float("inf")
    n = 0
    while n < max_restarts and (n == 0 or time.perf_counter() < deadline):
        n += 1
        start = [0, *(int(x) + 1 for x in rng.permutation(k - 1))]
        tour = _from_zero(polish(start, cost))
        length = sequence_length(tour, cost)
        if length < best_len - 1e-12:
            best, best_len = tour, length
    return TourResult(order=best, length=best_len, label="restarts+polish", restarts=n)
