"""The improved route learner (RTDP from the relaxation bound): admissible bound, the optimum at
site scale, chunked progress, and the plan's verdict (cap, fallback, labels, bounds)."""

from __future__ import annotations

import numpy as np
import pytest

from mavsurv.planning.learners import improved_params, paper_params
from mavsurv.planning.learners.relaxed import relaxed_bound
from mavsurv.planning.learners.rtdp import learn_rtdp
from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum, solve_exact
from mavsurv.planning.planner import PlanShortfall, plan
from mavsurv.survey.grid import king_distance_grid
from mavsurv.survey.random_maps import random_map, random_site_map
from mavsurv.survey.survey_map import SurveyMap

#: A small map on which RTDP needs about 100 trials (2,524 backups) from seed 0.
MULTI_TRIAL = {"seed": 46, "rows": 8, "cols": 8, "n_targets": 4, "max_no_fly": 10, "horizon": 30}


def _small_maps() -> list[SurveyMap]:
    maps = []
    for i in range(30):
        rows, cols = 5 + i % 5, 6 + i % 4
        maps.append(random_map(500 + i, rows=rows, cols=cols, n_targets=1 + i % 4, max_no_fly=8,
                               horizon=8 + (i * 7) % 30, n_blocks=i % 3, max_block=3))
    return maps


@pytest.mark.parametrize("invalid_move", ["end", "stay"])
def test_the_relaxation_bound_is_admissible_and_consistent_on_every_state(invalid_move: str) -> None:
    # horizons of 8..37 on 5x6..9x9 maps, so that the horizon often binds
    for m in _small_maps():
        mdp = PatrolMDP.from_map(m, RewardParams(invalid_move=invalid_move))  # type: ignore[arg-type]
        h = relaxed_bound(mdp)
        v = solve_exact(mdp)
        # every state on a cell an episode can reach (not on a no-fly cell, not walled off)
        reach = (king_distance_grid(m.grid, m.start, m.no_fly) >= 0).reshape(-1)
        on = np.tile(reach, mdp.n_masks * mdp.horizon)
        assert on.sum() > 0
        assert np.all(h[on] >= v[on] - 1e-9), (m.name, float(np.max(v[on] - h[on])))
        # consistent: no action's r + h(s') exceeds h(s), so max backups only lower values
        nxt, rew = mdp.next_state, mdp.reward
        h_next = np.where(nxt >= 0, h[np.maximum(nxt, 0)], 0.0)
        assert np.all((rew + h_next).max(axis=1)[on] <= h[on] + 1e-9), m.name


def _assert_optimal(m: SurveyMap) -> None:
    mdp = PatrolMDP.from_map(m)
    best = optimum(mdp).reward
    res = plan(m)  # the default method
    assert res.source == "learner" and res.proven_optimal and not res.capped and res.usable, m.name
    assert res.route.reward == pytest.approx(best, abs=1e-9), m.name
    assert res.bound == pytest.approx(best, abs=1e-9)
    assert res.route.reaches_end


@pytest.mark.parametrize("seed", range(2))
def test_the_default_reaches_the_optimum_on_25x25_site_maps(seed: int) -> None:
    _assert_optimal(random_site_map(seed, rows=25, cols=25, n_targets=6))


def test_the_default_reaches_the_optimum_on_a_30x30_map_with_8_targets() -> None:
    m = random_site_map(5, rows=30, cols=30, n_targets=8)
    assert m.horizon == 108 and 30 * 30 * 256 * 108 <= 25_000_000
    _assert_optimal(m)


@pytest.mark.site_scale
@pytest.mark.parametrize("seed", range(50))
def test_site_scale_the_default_reaches_999_per_mille_of_the_optimum_on_50_25x25_maps(seed: int) -> None:
    m = random_site_map(seed, rows=25, cols=25, n_targets=6 + seed % 3)
    best = optimum(PatrolMDP.from_map(m)).reward
    res = plan(m)
    assert res.route.reward >= 0.999 * best and res.source == "learner", m.name


@pytest.mark.site_scale
@pytest.mark.parametrize("seed", range(20))
def test_site_scale_the_default_reaches_the_optimum_on_30x30_maps_with_8_targets(seed: int) -> None:
    _assert_optimal(random_site_map(1000 + seed, rows=30, cols=30, n_targets=8))


def test_chunks_give_the_result_of_one_call_and_the_same_seed_the_same_route() -> None:
    mdp = PatrolMDP.from_map(random_map(**MULTI_TRIAL))
    seen: list[tuple[int, int]] = []
    a = learn_rtdp(mdp, 3, max_steps=10**6, chunk=7, progress=lambda d, t: seen.append((d, t)))
    b = learn_rtdp(mdp, 3, max_steps=10**6, chunk=10**6)
    assert a.trials > 10 and a.converged
    assert (a.steps, a.trials, a.actions) == (b.steps, b.trials, b.actions)
    assert np.array_equal(a.values, b.values)
    assert seen[0] == (0, 10**6) and seen[-1] == (a.steps, 10**6)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen) and len(seen) > 10
    assert a.reward == pytest.approx(optimum(mdp).reward, abs=1e-9)
    assert a.start_bound >= a.upper_bound >= a.reward - 1e-9


def test_a_capped_default_falls_back_to_the_exact_dp_and_says_so() -> None:
    m = random_map(**MULTI_TRIAL)
    best = optimum(PatrolMDP.from_map(m)).reward
    res = plan(m, params=improved_params(max_steps=100))
    assert res.source == "fallback-exact" and res.capped and res.proven_optimal and res.usable
    assert res.route.reward == pytest.approx(best, abs=1e-9) and res.bound == res.route.reward
    learner = res.route.extra["learner"]
    assert learner["iterations"] >= 100 and learner["reward"] <= best + 1e-9
    assert learner["upper_bound"] >= best - 1e-9
    assert "fallback-exact" in res.notes[0] and "cap of 100 iterations" in res.notes[0]
    assert res.summary()["value_source"] == "fallback-exact"


def test_a_capped_learner_without_fallback_has_a_valid_bound_and_is_refused() -> None:
    m = random_map(**MULTI_TRIAL)
    best = optimum(PatrolMDP.from_map(m)).reward
    res = plan(m, params=improved_params(max_steps=100), fallback=False)
    assert res.source == "learner" and res.capped and not res.proven_optimal and not res.usable
    assert res.bound >= best - 1e-9 and res.bound >= res.route.reward  # the learned V(s0) bounds the optimum
    assert res.gap_bound >= 1.0 - res.route.reward / best - 1e-9
    with pytest.raises(PlanShortfall, match="cap of 100 iterations") as err:
        res.require_usable()
    assert err.value.exit_code == 1 and "\n" not in str(err.value)
    res.require_usable(allow_partial=True)  # kept when asked


def test_a_capped_paper_run_is_a_problem_against_the_dp_optimum(paper_map: SurveyMap) -> None:
    res = plan(paper_map, method="paper", params=paper_params(max_steps=1000))
    assert res.capped and res.source == "learner" and res.bound == pytest.approx(42.0)
    assert res.bound_source == "dynamic programming" and not res.proven_optimal
    assert any("cap of 1,000" in p for p in res.problems)
    assert any("does not reach the end" in p for p in res.problems) and not res.mission_ok


def test_an_unreachable_end_is_a_problem_even_for_the_exact_optimum() -> None:
    m = SurveyMap.from_dict({
        "name": "far", "origin": {"lat_deg": 47.4, "lon_deg": 8.5, "alt_m": 400.0}, "cell_size_m": 10,
        "rows": 6, "cols": 6, "altitude_m": 20, "start": [0, 0], "end": [0, 1],
        "targets": [{"name": "a", "cell": [5, 5]}], "horizon": 6,
    })
    # the target (4.5 at action 5) beats the end (-0.1 at action 1); the end is then out of reach
    for method in ("exact", "improved"):
        res = plan(m, method=method)
        assert res.route.reward == pytest.approx(4.5) and res.proven_optimal
        assert not res.route.reaches_end and not res.mission_ok
        assert res.problems == ("the route does not reach the end cell [0,1] (the optimum does not: within "
                                "the horizon, landing there earns less)",)
