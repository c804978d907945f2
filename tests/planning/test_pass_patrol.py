"""The pass-count patrol learner and the pass-rate LP bound (issue 18 items 3 and 4).

* Patrol at 20 targets (weights 1–5): the default plan is never worse than tour +
  ``insert_passes`` on 10 seeded maps, and names what produced its value.
* The window, interval and pass-rate LP bounds are below the best cell loop over every cyclic visit
  sequence of up to ``2K`` passes (flown as cell loops, ``evaluate_loop``) on 32
  small random maps: that brute-force figure is an upper figure for the optimum over
  all walks, so a valid bound over every walk must stay below it (no clamp: the
  assertion can fail).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mavsurv.planning import evaluate_loop, plan_loop
from mavsurv.planning.patrol.bounds import interval_bound, window_bound
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.planning.patrol.lp_bound import rate_lp_bound
from mavsurv.planning.patrol.pass_learner import build_loop, learn_passes, seq_value
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.survey_map import SurveyMap

SPEED_M_S, HOLD_S = 5.0, 5.0


def _weighted(seed: int, n: int, k: int, max_weight: int = 5) -> SurveyMap:
    return random_patrol_map(seed, rows=n, cols=n, n_targets=k, n_blocks=max(2, n // 5), max_block=max(2, n // 8),
                             objective="patrol", weighted=True, max_weight=max_weight)


def _legs(smap: SurveyMap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    k = smap.n_targets
    graph = MoveGraph.build(smap, hold_m=HOLD_S * SPEED_M_S)
    cost = graph.terminal_distances()[:k, :k] / SPEED_M_S
    w = np.array([t.weight for t in smap.targets], dtype=float)
    ret = np.full(k, 2.0 * smap.grid.cell_size_m / SPEED_M_S + HOLD_S)
    return cost, w, ret


@pytest.mark.parametrize("seed", range(10))
def test_patrol_at_20_targets_is_never_worse_than_tour_plus_insertion(seed: int) -> None:
    smap = _weighted(seed, 30, 20)
    heur = plan_loop(smap, patrol_solver="insertion", seed=seed)
    plan = plan_loop(smap, seed=seed)
    assert plan.value <= heur.value * (1 + 1e-9)
    if plan.value < heur.value * (1 - 1e-9):  # the pass-count loop was flown: it says which part made it
        assert plan.solver.split("+")[0] in ("learner", "pass-sweep")
        assert plan.stats["pass_value_s"] < plan.stats["insertion_value_s"]
    else:
        assert plan.solver == heur.solver
    assert plan.lower_bound <= plan.value


def test_the_pass_learner_is_seeded_and_its_loops_pass_every_target() -> None:
    smap = _weighted(3, 30, 12)
    cost, w, _ = _legs(smap)
    tour = list(range(12))
    a = learn_passes(cost, w, tour, seed=4, trials=60)
    b = learn_passes(cost, w, tour, seed=4, trials=60)
    assert a.seq == b.seq and a.value == b.value and a.trials == 60
    assert set(a.seq) == set(range(12)) and a.seq[0] == 0
    assert all(a.seq[i] != a.seq[(i + 1) % len(a.seq)] for i in range(len(a.seq)))
    assert a.value == pytest.approx(seq_value(a.seq, cost, w), rel=1e-12)
    assert a.value <= a.learned_value
    # four rounds, target 0 in every round, the others in one or two: the counts as built
    passes = [4] + [1 + (i % 2) for i in range(1, 12)]
    seq = build_loop(tour, passes, 4, spread=True)
    assert [seq.count(i) for i in range(12)] == passes


@pytest.mark.parametrize("seed", range(32))
def test_the_pass_rate_lp_is_below_the_brute_force_optimum(seed: int) -> None:
    k = 3 + seed % 2
    smap = random_patrol_map(seed, rows=7, cols=7, n_targets=k, n_blocks=2, max_block=2, objective="patrol",
                             weighted=True, max_weight=3 + 2 * (seed % 3 == 0))
    cost, w, ret = _legs(smap)
    graph = MoveGraph.build(smap, hold_m=HOLD_S * SPEED_M_S)
    term = graph.terminals
    legs = graph.paths([(term[a], term[b]) for a in range(k) for b in range(k) if a != b])
    best = np.inf
    for n in range(k, 2 * k + 1):
        for rest in itertools.product(range(k), repeat=n - 1):
            seq = (0, *rest)
            if len(set(seq)) < k or any(seq[i] == seq[(i + 1) % n] for i in range(n)):
                continue
            cells = [smap.grid.cell(term[0])]
            for i in range(n):
                cells.extend(legs[(term[seq[i]], term[seq[(i + 1) % n]])][1:])
            best = min(best, evaluate_loop(smap, cells, SPEED_M_S, HOLD_S).worst_weighted_lag_s)
    lp = rate_lp_bound(cost, w, ret)
    assert 0 < lp <= best * (1 + 1e-9)
    plan = plan_loop(smap, objective="patrol", seed=seed)
    assert plan.lower_bound <= best * (1 + 1e-9)
    assert "windows" in plan.bound_source
    w_b = window_bound(cost, w, ret)
    assert 0 < w_b <= best * (1 + 1e-9)
    i_b = interval_bound(cost, w, held_karp(cost).length)
    assert 0 < i_b <= best * (1 + 1e-9)
