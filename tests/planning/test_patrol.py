"""Tour and patrol planners (issue 9): RL against the baselines, bounds, legality, weights."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mavsurv.planning import LoopPlan, evaluate_loop, plan_loop
from mavsurv.planning.patrol.bounds import one_tree_bound, patrol_bound
from mavsurv.planning.patrol.exact_patrol import exact_patrol
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.planning.patrol.learner import TourLearnerParams, learn_tour
from mavsurv.planning.patrol.ortools_tour import ortools_tour
from mavsurv.planning.patrol.patrol_learner import learn_patrol, model_for, objective
from mavsurv.survey.grid import move_allowed
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.survey_map import SurveyMap

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
ESTATE = MISSIONS / "estate-50x50.yaml"
HARBOUR = MISSIONS / "harbour-patrol-12x12.yaml"


def _brute_tour(c: np.ndarray) -> float:
    k = c.shape[0]
    return min(sum(c[s[i], s[(i + 1) % k]] for i in range(k)) for s in ((0, *q) for q in itertools.permutations(range(1, k))))


def _assert_legal(lp: LoopPlan) -> None:
    smap = lp.route.survey_map
    for cells in (lp.loop, lp.route.cells):
        for a, b in itertools.pairwise(cells):
            move = (b[0] - a[0], b[1] - a[1])
            assert max(map(abs, move)) == 1
            assert move_allowed(smap.grid, smap.no_fly, a, move), (a, b)
    assert lp.loop[0] == lp.loop[-1]
    i0, i1 = lp.route.loop_span
    assert lp.route.cells[i0:i1 + 1] == lp.loop
    assert lp.route.cells[0] == smap.start and lp.route.cells[-1] == smap.end
    assert set(smap.target_cells) <= set(lp.loop)
    assert lp.lower_bound <= lp.value + 1e-9


def test_bundled_loop_maps_are_the_two_patrol_maps(bundled_loop_maps: dict[str, SurveyMap]) -> None:
    assert set(bundled_loop_maps) == {"estate-50x50", "harbour-patrol-12x12"}


@pytest.mark.parametrize("name", ["paper-6x6", "nofly-6x6", "harbour-8x8", "campus-10x10"])
@pytest.mark.parametrize("goal", ["tour", "patrol"])
def test_rl_against_the_baselines_on_every_bundled_route_map(name: str, goal: str) -> None:
    smap = SurveyMap.from_yaml(MISSIONS / f"{name}.yaml", objective=goal)
    rl = plan_loop(smap, tour_solver="learner", patrol_solver="learner")
    ex = plan_loop(smap, method="exact")
    _assert_legal(rl)
    _assert_legal(ex)
    assert rl.value <= (1.01 if goal == "tour" else 1.02) * ex.value


@pytest.mark.parametrize("k", [2, 3, 5, 7, 8])
def test_held_karp_equals_brute_force(k: int) -> None:
    rng = np.random.default_rng(k)
    p = rng.random((k, 2)) * 100
    c = np.linalg.norm(p[:, None] - p[None], axis=2)
    r = held_karp(c)
    assert r.length == pytest.approx(_brute_tour(c), rel=1e-12)
    assert sorted(r.order) == list(range(k))
    assert sum(c[r.order[i], r.order[(i + 1) % k]] for i in range(k)) == pytest.approx(r.length, rel=1e-12)


def test_one_tree_and_ortools_against_held_karp() -> None:
    rng = np.random.default_rng(5)
    for _ in range(3):
        p = rng.random((12, 2)) * 100
        c = np.linalg.norm(p[:, None] - p[None], axis=2)
        hk = held_karp(c).length
        assert one_tree_bound(c, hk * 1.1) <= hk + 1e-9
        assert ortools_tour(c, 1).length == pytest.approx(hk, rel=1e-6)


def test_tour_learner_reaches_the_optimum_and_proves_it() -> None:
    rng = np.random.default_rng(11)
    p = rng.random((10, 2)) * 100
    c = np.linalg.norm(p[:, None] - p[None], axis=2)
    res = learn_tour(c, seed=3, params=TourLearnerParams(polish_top=0, time_limit_s=20.0))
    assert res.converged  # V(root) met the best trial: certified optimal by the learner itself
    assert res.length == pytest.approx(held_karp(c).length, rel=1e-12)
    assert res.states < 10 * 2**10  # only visited states are stored


def test_tour_same_seed_same_loop() -> None:
    smap = random_patrol_map(3, rows=20, cols=20, n_targets=9, n_blocks=4, max_block=4)
    a = plan_loop(smap, seed=4, tour_solver="learner")
    b = plan_loop(smap, seed=4, tour_solver="learner")
    assert a.loop == b.loop


def test_bundled_estate_rl_within_1pct_of_held_karp() -> None:
    smap = SurveyMap.from_yaml(ESTATE)
    assert smap.n_targets == 16 and smap.no_fly and smap.grid.rows == smap.grid.cols == 50
    rl = plan_loop(smap, tour_solver="learner")
    hk = plan_loop(smap, method="exact")
    _assert_legal(rl)
    _assert_legal(hk)
    assert hk.solver == "heldkarp" and hk.lower_bound == pytest.approx(hk.value, rel=1e-12)
    assert rl.value <= 1.01 * hk.value
    assert rl.lower_bound == pytest.approx(hk.value, rel=1e-12)  # Held-Karp ran: its value is the bound


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_maps_tour_rl_equals_held_karp(seed: int) -> None:
    smap = random_patrol_map(seed, rows=15, cols=15, n_targets=7, n_blocks=4, max_block=4)
    rl, ex = plan_loop(smap, tour_solver="learner"), plan_loop(smap, method="exact")
    _assert_legal(rl)
    assert rl.value == pytest.approx(ex.value, rel=1e-9)


def test_random_map_beyond_held_karp_uses_ortools_and_a_1tree_bound() -> None:
    smap = random_patrol_map(4, rows=30, cols=30, n_targets=20, n_blocks=6, max_block=5)
    ex = plan_loop(smap, method="exact", time_limit_s=1.0)
    rl = plan_loop(smap, tour_solver="learner")
    assert ex.solver == "ortools" and "1-tree" in ex.bound_source
    _assert_legal(rl)
    assert ex.lower_bound <= rl.value and ex.lower_bound <= ex.value
    assert rl.value <= 1.03 * ex.value


def test_patrol_rl_matches_exact_on_the_bundled_weighted_map() -> None:
    smap = SurveyMap.from_yaml(HARBOUR)
    rl, ex = plan_loop(smap, patrol_solver="learner"), plan_loop(smap, method="exact")
    _assert_legal(rl)
    _assert_legal(ex)
    assert rl.value <= 1.02 * ex.value
    assert ex.lower_bound == pytest.approx(ex.value, rel=1e-9)  # the triple bound proves the harbour loop optimal


@pytest.mark.parametrize("seed", [0, 1])
def test_random_weighted_patrols_rl_within_2pct_of_exact(seed: int) -> None:
    smap = random_patrol_map(seed, rows=12, cols=12, n_targets=5, n_blocks=3, max_block=3, objective="patrol",
                             weighted=True)
    rl, ex = plan_loop(smap, seed=seed, patrol_solver="learner"), plan_loop(smap, method="exact")
    _assert_legal(rl)
    assert rl.value <= 1.02 * ex.value


def _heavy_map(weight: float) -> SurveyMap:
    return SurveyMap.from_dict({
        "name": "heavy", "origin": {"lat_deg": 47.0, "lon_deg": 8.0}, "cell_size_m": 10, "rows": 3, "cols": 21,
        "altitude_m": 20, "start": [0, 10], "objective": "patrol",
        "targets": [{"name": "west", "cell": [1, 0]}, {"name": "hub", "cell": [1, 10], "weight": weight},
                    {"name": "east", "cell": [1, 20]}],
    })


def test_a_heavy_target_is_passed_more_often_when_that_lowers_the_objective() -> None:
    heavy = plan_loop(_heavy_map(4.0))
    passes = heavy.evaluation.passes
    assert passes["hub"] > passes["west"] and passes["hub"] >= 2
    assert heavy.value < heavy.stats["tour_value_s"]  # once per loop would be worse
    light = plan_loop(_heavy_map(1.0))
    assert light.evaluation.passes["hub"] == 1


def test_evaluate_loop_by_hand() -> None:
    smap = _heavy_map(2.0)
    # west -> hub -> east and back along row 1: 40 moves of 10 m
    out = [(1, c) for c in range(21)]
    loop = (*out, *reversed(out[:-1]))
    ev = evaluate_loop(smap, loop, speed_m_s=5.0, hold_s=3.0)
    assert ev.length_m == 400.0
    assert ev.period_s == 80.0 + 4 * 3.0  # hub passed twice, west and east once
    assert ev.time_lags_s == {"west": 92.0, "hub": 46.0, "east": 92.0}
    assert ev.worst_weighted_lag_s == 92.0


def test_patrol_bound_never_exceeds_the_exact_optimum() -> None:
    for seed in range(3):
        smap = random_patrol_map(seed, rows=10, cols=10, n_targets=4, n_blocks=2, max_block=3,
                                 objective="patrol", weighted=True)
        g = MoveGraph.build(smap, hold_m=25.0)
        c = g.terminal_distances()[:4, :4] / 5.0
        w = np.array([t.weight for t in smap.targets])
        ret = np.full(4, 2 * 10 / 5.0 + 5.0)
        hk = held_karp(c)
        floor = patrol_bound(c, w, ret, hk.length, hk.length)
        model = model_for(c, w, ret, 0.0, 8)
        ex = exact_patrol(model, hk.order)
        assert ex.complete and floor <= ex.value + 1e-9
        learned = learn_patrol(model_for(c, w, ret, floor, 8), seed=seed, time_limit_s=10.0, incumbent=hk.order)
        assert learned.value == pytest.approx(ex.value, rel=1e-9)
        assert objective(learned.seq, model) == pytest.approx(learned.value, rel=1e-12)


def test_corner_cut_never_taken() -> None:
    # (1,1) -> (0,0) diagonally would be shortest but clips the corner of no-fly (0,1): go via (1,0)
    smap = SurveyMap.from_dict({
        "name": "corner", "origin": {"lat_deg": 47.0, "lon_deg": 8.0}, "cell_size_m": 10, "rows": 4, "cols": 4,
        "altitude_m": 20, "start": [3, 3], "objective": "tour",
        "targets": [{"name": "a", "cell": [0, 0]}, {"name": "b", "cell": [1, 1]}, {"name": "c", "cell": [3, 0]}],
        "no_fly": [[0, 1]],
    })
    for method in ("improved", "exact"):
        lp = plan_loop(smap, method=method)
        _assert_legal(lp)
        assert not any({a, b} == {(0, 0), (1, 1)} for a, b in itertools.pairwise(lp.loop))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(2, 6), objective_name=st.sampled_from(["tour", "patrol"]))
def test_no_illegal_move_in_any_loop(seed: int, k: int, objective_name: str) -> None:
    smap = random_patrol_map(seed, rows=9, cols=9, n_targets=k, n_blocks=5, max_block=3, objective=objective_name,
                             weighted=objective_name == "patrol")
    lp = plan_loop(smap, seed=seed, time_limit_s=0.3)
    _assert_legal(lp)
    assert math.isfinite(lp.gap)


@pytest.mark.parametrize("seed", [0, 1])
def test_default_patrol_at_8_targets_never_worse_than_tour_plus_insertion(seed: int) -> None:
    smap = random_patrol_map(seed, rows=20, cols=20, n_targets=8, n_blocks=4, max_block=3, objective="patrol",
                             weighted=True)
    default = plan_loop(smap, seed=seed, time_limit_s=2.0)
    heuristic = plan_loop(smap, seed=seed, patrol_solver="insertion")
    assert default.value <= heuristic.value * (1 + 1e-9)
    if default.solver.startswith("learner"):
        assert default.stats["learned_value_s"] < default.stats["tour_value_s"]
    else:  # the learner did not beat the tour: the heuristic's loop is flown, credited to the tour solver
        assert default.value == pytest.approx(heuristic.value, rel=1e-9)
        assert default.solver == heuristic.solver
