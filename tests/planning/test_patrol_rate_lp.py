"""The pass-rate LP with its two reductions (no repeated pass, shuttles) against exact patrols (issue 18 item 4).

* On 32 small random weighted maps (3–5 targets, weights up to 5) every form of
  :func:`.lp_bound.rate_lp_bound` and the plan's reported bound stay below the exhaustive
  patrol optimum within ``2K`` passes (:func:`.exact_patrol.exact_patrol`: a real loop's
  model value, so an upper figure for the optimum over every walk; no clamp, the
  assertions can fail).
* The same with every proper subset of targets seeded as cut sets (a re-plan's ``seed_sets``: any set
  gives valid rows), and the window bound started from random multipliers, each below the optimum.
* A re-plan's LP seeded from the old plan's cut sets (``route.json``'s ``bound_memory``) solves fewer
  LPs than a cold one after every kind of site change, for a bound within 0.1 % of the cold one.
* On a 20-target map the LP without out-and-back legs, with the shuttle terms and the cuts with time, is
  measurably higher than the LP before and than the combinatorial bound, and it is
  what the plan reports.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from mavsurv.planning import plan_loop
from mavsurv.planning.patrol import bounds as bounds_mod
from mavsurv.planning.patrol.baselines import lkh_tour
from mavsurv.planning.patrol.bounds import patrol_bound, window_bound
from mavsurv.planning.patrol.exact_patrol import exact_patrol
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.planning.patrol.lp_bound import plan_rounds, rate_lp, rate_lp_bound
from mavsurv.planning.patrol.patrol_learner import model_for
from mavsurv.planning.patrol.warm import warm_from_plan
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.site_changes import SITE_CHANGES, changed_map
from mavsurv.survey.survey_map import SurveyMap

SPEED_M_S, HOLD_S = 5.0, 5.0


def _legs(smap: SurveyMap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    k = smap.n_targets
    cost = MoveGraph.build(smap, hold_m=HOLD_S * SPEED_M_S).terminal_distances()[:k, :k] / SPEED_M_S
    w = np.array([t.weight for t in smap.targets], dtype=float)
    ret = np.full(k, 2.0 * smap.grid.cell_size_m / SPEED_M_S + HOLD_S)
    return cost, w, ret


@pytest.mark.parametrize("seed", range(32))
def test_every_rate_lp_is_below_the_exact_patrol(seed: int) -> None:
    k = 3 + seed % 3
    smap = random_patrol_map(1000 + seed, rows=9, cols=9, n_targets=k, n_blocks=2, max_block=2, objective="patrol",
                             weighted=True, max_weight=5)
    cost, w, ret = _legs(smap)
    hk = held_karp(cost)
    floor = patrol_bound(cost, w, ret, hk.length, hk.length)
    ex = exact_patrol(model_for(cost, w, ret, floor, 2 * k), tuple(hk.order), 120.0)
    assert ex.complete
    best = ex.value
    old = rate_lp_bound(cost, w, ret, self_legs=True)
    plain = rate_lp_bound(cost, w, ret)
    shuttles = rate_lp_bound(cost, w, ret, floor=floor, rounds=plan_rounds(k))
    for lp in (old, plain, shuttles):
        assert 0 < lp <= best * (1 + 1e-9)
    assert floor <= best * (1 + 1e-9)
    assert plain >= old * (1 - 1e-6)  # fewer legs: never lower
    assert shuttles >= plain * (1 - 1e-6)  # more constraints: never lower
    plan = plan_loop(smap, objective="patrol", seed=seed)
    assert plan.lower_bound <= best * (1 + 1e-9)
    assert plan.lower_bound >= max(floor, shuttles) * (1 - 1e-9)
    assert "pass-rate LP" in plan.bound_source
    every = [frozenset(c) for r in range(1, k) for c in combinations(range(k), r)]
    full = rate_lp(cost, w, ret, floor=floor, rounds=plan_rounds(k), seed_sets=every)
    assert shuttles * (1 - 1e-6) <= full.bound <= best * (1 + 1e-9)  # every cut: never lower, still a bound
    assert full.solves == 1  # nothing left to separate


@pytest.mark.parametrize("seed", range(3))
def test_a_window_bound_from_any_multipliers_is_below_the_exact_window_bound(seed: int, monkeypatch) -> None:
    """Beyond 13 targets the window bound's paths are 1-tree bounds; from any start multipliers (a re-plan's
    old ones, here random) each stays below the Held–Karp path that the exact form uses in its place."""
    smap = random_patrol_map(2000 + seed, rows=30, cols=30, n_targets=15, n_blocks=4, max_block=3,
                             objective="patrol", weighted=True, max_weight=3)
    cost, w, ret = _legs(smap)
    rng = np.random.default_rng(seed)
    starts = {float(t): rng.normal(0.0, 20.0, size=len(w) + 1) for t in set(w)}
    out: dict[float, np.ndarray] = {}
    warm = window_bound(cost, w, ret, start=starts, out=out)
    assert out and all(p.shape == (len(w) + 1,) for p in out.values())  # the 1-tree ran and kept its multipliers
    monkeypatch.setattr(bounds_mod, "WINDOW_EXACT", 15)
    exact = window_bound(cost, w, ret)
    assert 0 < warm <= exact * (1 + 1e-9)


def test_a_replan_lp_seeded_from_the_old_cut_sets_solves_fewer_lps() -> None:
    smap = random_patrol_map(1, rows=50, cols=50, n_targets=20, n_blocks=10, max_block=6, objective="patrol",
                             weighted=True, max_weight=5)
    old = plan_loop(smap, seed=1)
    warm = warm_from_plan(old)  # the route.json round trip
    cold_solves = hot_solves = 0
    for kind in SITE_CHANGES:
        new = changed_map(smap, kind, 1, near=old.loop)
        cost, w, ret = _legs(new)
        floor = patrol_bound(cost, w, ret, 0.0, lkh_tour(cost).length)
        memory = warm.bound_memory_for(new)
        assert memory is not None and memory.cut_sets
        cold = rate_lp(cost, w, ret, floor=floor, rounds=plan_rounds(new.n_targets))
        hot = rate_lp(cost, w, ret, floor=floor, rounds=plan_rounds(new.n_targets), seed_sets=memory.cut_sets)
        assert hot.bound >= cold.bound * (1 - 1e-3), kind  # measured 0.9995-1.0025
        assert hot.solves <= cold.solves, kind
        cold_solves, hot_solves = cold_solves + cold.solves, hot_solves + hot.solves
    assert hot_solves < 0.6 * cold_solves, (hot_solves, cold_solves)  # measured 8 against 18


def test_the_reductions_raise_the_lp_on_a_20_target_map() -> None:
    smap = random_patrol_map(1, rows=50, cols=50, n_targets=20, n_blocks=10, max_block=6, objective="patrol",
                             weighted=True, max_weight=5)
    cost, w, ret = _legs(smap)
    plan = plan_loop(smap, seed=1)
    old = rate_lp_bound(cost, w, ret, self_legs=True)
    plain = rate_lp_bound(cost, w, ret)
    floor = plan.stats.get("combinatorial_bound_s")
    assert floor is not None
    shuttles = rate_lp_bound(cost, w, ret, floor=float(floor), rounds=plan_rounds(20))
    assert plain > 1.2 * old  # measured 1748.5 against 1370.3 s
    assert shuttles > 1.05 * plain  # measured 1931.9 s (shuttles and cuts with time)
    assert shuttles > 1.15 * float(floor)  # the round trips, triples, windows, intervals: 1563.1 s
    assert plan.stats["rate_lp_bound_s"] == pytest.approx(shuttles, rel=1e-12)
    assert plan.lower_bound == pytest.approx(shuttles, rel=1e-12)
    assert plan.value > plan.lower_bound


def test_with_equal_weights_the_lp_meets_the_exact_loop() -> None:
    """All weights 2: the best loop is the best tour, and the LP (a subtour LP then) proves it."""
    smap = random_patrol_map(3, rows=12, cols=12, n_targets=5, n_blocks=3, max_block=3, objective="patrol",
                             weighted=True)
    assert {t.weight for t in smap.targets} == {2.0}
    plan = plan_loop(smap, method="exact")
    assert plan.stats["complete"] is True
    assert plan.stats["rate_lp_bound_s"] > plan.stats["combinatorial_bound_s"] * 1.005  # 172.91 against 171.88 s
    assert plan.value * (1 - 1e-6) <= plan.lower_bound <= plan.value * (1 + 1e-9)  # met, to the LP's 1e-7 margin
