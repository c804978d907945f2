"""The learners: kernel vs the pure-Python reference, determinism, tiny-map optimum."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mavsurv.planning.learners import LearnerParams, improved_params, learn, paper_params, scheduled_params
from mavsurv.planning.learners.python_ref import learn_python
from mavsurv.planning.learners.rng import seed_state
from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
from mavsurv.survey.survey_map import SurveyMap


def test_kernel_is_bit_identical_to_the_python_reference(paper_mdp: PatrolMDP) -> None:
    p = paper_params(record_history=False, max_steps=120_000)
    for seed in (0, 7):
        out = learn(paper_mdp, p, seed)
        ref_values, ref_steps = learn_python(paper_mdp, p, seed_state(seed))
        assert out.steps == ref_steps
        assert np.array_equal(out.values, np.asarray(ref_values))


def test_kernel_matches_reference_through_a_whole_run(tiny_map: SurveyMap) -> None:
    mdp = PatrolMDP.from_map(tiny_map)
    p = paper_params(record_history=False)
    out = learn(mdp, p, 11)
    ref_values, ref_steps = learn_python(mdp, p, seed_state(11))
    assert not out.capped and out.phases_run == 11
    assert out.steps == ref_steps and np.array_equal(out.values, np.asarray(ref_values))


@pytest.mark.parametrize("make", [paper_params, scheduled_params, improved_params])
def test_same_seed_same_values_and_route(paper_mdp: PatrolMDP, make) -> None:
    p = make(max_steps=400_000)
    a, b, c = learn(paper_mdp, p, 5), learn(paper_mdp, p, 5), learn(paper_mdp, p, 6)
    assert np.array_equal(a.values, b.values) and a.actions == b.actions and a.steps == b.steps
    assert a.history is not None and b.history is not None
    assert np.array_equal(a.history.dv, b.history.dv)
    assert not np.array_equal(a.values, c.values)


@pytest.mark.parametrize("make", [paper_params, scheduled_params, improved_params])
def test_each_learner_reaches_the_optimum_on_a_tiny_map(tiny_map: SurveyMap, make) -> None:
    mdp = PatrolMDP.from_map(tiny_map)
    best = optimum(mdp).reward
    assert best == pytest.approx(14.4)
    for seed in range(5):
        out = learn(mdp, make(record_history=False), seed)
        assert out.reward == pytest.approx(best, abs=1e-9), seed
        assert not out.capped


def test_paper_method_on_the_paper_map_matches_a_careful_reading(paper_mdp: PatrolMDP) -> None:
    # the check: a careful reading scores about 39.6 +- 1.0 at about 1.16 M steps
    rewards, steps = [], []
    for seed in range(12):
        out = learn(paper_mdp, paper_params(record_history=False), seed)
        rewards.append(out.reward)
        steps.append(out.steps)
        assert out.phases_run == 11 and not out.capped
    assert 38.5 <= np.mean(rewards) <= 40.5
    assert 0.8e6 <= np.mean(steps) <= 1.4e6


def test_scheduled_runs_exactly_320000_steps_in_11_phases(paper_mdp: PatrolMDP) -> None:
    out = learn(paper_mdp, scheduled_params(), 0)
    assert out.steps == 320_000 and out.phases_run == 11
    assert out.history is not None
    starts = [it for it, _ in out.history.phase_starts]
    assert starts[0] == 5000 and all(b - a in (28_636, 28_637) for a, b in zip(starts, starts[1:], strict=False))


def test_improved_route_is_a_greedy_route_with_its_reward(paper_mdp: PatrolMDP) -> None:
    out = learn(paper_mdp, improved_params(), 0)
    assert paper_mdp.evaluate_actions(list(out.actions)) == out.reward == pytest.approx(42.0)
    assert out.history is not None and out.history.phase_starts == [(0, 1.0)]


def test_capped_run_says_so(paper_mdp: PatrolMDP) -> None:
    out = learn(paper_mdp, paper_params(c_avg=0.0, c_std=0.0, max_steps=50_000), 0)
    assert out.capped and out.steps == 50_000


def test_params_validation() -> None:
    with pytest.raises(ValueError, match="backup"):
        LearnerParams(backup="sarsa")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="phase_steps"):
        LearnerParams(phase_criterion="fixed")
    with pytest.raises(ValueError, match="window"):
        LearnerParams(n_c=100)  # 100 steps / N_u = 1 value
    assert paper_params(n_c_unit="values").n_c_window == 2000
    assert paper_params(epsilon_meaning="random").greedy_probs[0] == 1.0
    assert len(paper_params(learn_last_phase=False).greedy_probs) == 10


def test_stay_reading_runs(paper_map: SurveyMap) -> None:
    mdp = PatrolMDP.from_map(paper_map, RewardParams(invalid_move="stay"))
    out = learn(mdp, improved_params(invalid_move="stay"), 0)
    assert out.reward == pytest.approx(42.0)
    with pytest.raises(ValueError, match="invalid_move"):
        learn(mdp, improved_params(), 0)


def test_v_greedy_reading_runs(paper_mdp: PatrolMDP) -> None:
    out = learn(paper_mdp, replace(paper_params(record_history=False), greedy="v"), 0)
    assert np.isfinite(out.reward) and out.steps > 0


def test_branchless_look_ahead_equals_a_linear_scan(paper_mdp: PatrolMDP) -> None:
    from mavsurv.planning.learners.kernel import _look_ahead

    rng = np.random.default_rng(4)
    # values on a 0.1 grid so that many actions tie exactly
    values = np.append(np.round(rng.random(paper_mdp.n_states) * 3, 1), 0.0)
    ns, r = paper_mdp.next_state_or_terminal, paper_mdp.reward
    for s in rng.choice(paper_mdp.n_states, 400, replace=False):
        q = r[s] + 0.99 * values[ns[s]]
        for off in range(8):
            order = [(off + k) % 8 for k in range(8)]
            want = max(order, key=lambda a: (q[a], -order.index(a)))  # first maximal in scan order
            a, qmax = _look_ahead(ns, r, values, int(s), 0.99, off)
            assert a == want and qmax == q.max()
