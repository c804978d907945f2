"""A learning trial run in chunks of steps (for the progress bar) equals the trial run in one call.

The chunked run is a different numba specialisation (its loop state lives in ``carry``
between calls), so every table, counter and history is compared bit for bit with the
one-call run of the same seed, with chunk lengths that split ΔV batches and ε phases.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mavsurv.planning.learners import LearnerParams, improved_params, learn, paper_params, scheduled_params
from mavsurv.planning.learners.run import PROGRESS_CHUNK_STEPS, LearnOutcome, step_budget
from mavsurv.planning.mdp import PatrolMDP, RewardParams
from mavsurv.planning.planner import plan
from mavsurv.survey.survey_map import SurveyMap


def _assert_identical(a: LearnOutcome, b: LearnOutcome) -> None:
    assert np.array_equal(a.values, b.values)
    assert (a.steps, a.actions, a.reward, a.phases_run, a.capped) == (b.steps, b.actions, b.reward, b.phases_run,
                                                                      b.capped)
    assert (a.history is None) == (b.history is None)
    if a.history is not None and b.history is not None:
        for x, y in ((a.history.dv_iterations, b.history.dv_iterations), (a.history.dv, b.history.dv),
                     (a.history.avg_pct, b.history.avg_pct), (a.history.std_pct, b.history.std_pct)):
            assert np.array_equal(x, y, equal_nan=True)
        assert a.history.phase_starts == b.history.phase_starts


@pytest.mark.parametrize("make", [paper_params, scheduled_params], ids=["paper", "scheduled"])
@pytest.mark.parametrize("chunk", [PROGRESS_CHUNK_STEPS, 12_345, 99_999])
def test_chunks_give_the_tables_of_one_call(paper_mdp: PatrolMDP, make, chunk: int) -> None:
    p = make()
    for seed in (0, 3):
        whole = learn(paper_mdp, p, seed)
        chunked = learn(paper_mdp, p, seed, chunk_steps=chunk)
        assert not whole.capped and whole.steps > 3 * chunk  # the run really was split
        _assert_identical(whole, chunked)


@pytest.mark.parametrize("params", [
    paper_params(max_steps=230_001),  # capped mid-phase, mid-batch
    paper_params(alpha="harmonic", dv_mode="update_sum", dv_max_over="window", greedy="v", tie_break="first"),
    scheduled_params(n_random=0, learn_random_steps=False),
    improved_params(init="bound"),  # the residual criterion: check episodes carried across chunks
], ids=["paper-capped", "paper-variants", "scheduled-no-random", "bound-residual"])
@pytest.mark.parametrize("dense", [True, False], ids=["dense", "computed"])
def test_chunks_carry_every_part_of_the_loop_state(paper_mdp: PatrolMDP, params: LearnerParams,
                                                   dense: bool) -> None:
    whole = learn(paper_mdp, params, 7, dense=dense)
    _assert_identical(whole, learn(paper_mdp, params, 7, dense=dense, chunk_steps=4_321))
    if params.init == "bound":  # few steps: chunks of 1 step are affordable
        _assert_identical(whole, learn(paper_mdp, params, 7, dense=dense, chunk_steps=1))


def test_chunks_of_one_step_on_a_stay_map(tiny_map: SurveyMap) -> None:
    mdp = PatrolMDP.from_map(tiny_map, RewardParams(invalid_move="stay"))
    p = paper_params(invalid_move="stay", max_steps=20_000, n_random=500)
    _assert_identical(learn(mdp, p, 2), learn(mdp, p, 2, chunk_steps=1))


@pytest.mark.parametrize("make", [paper_params, scheduled_params], ids=["paper", "scheduled"])
def test_progress_counts_steps_against_the_budget(paper_mdp: PatrolMDP, make) -> None:
    p = make(record_history=False)
    seen: list[tuple[int, int]] = []
    out = learn(paper_mdp, p, 1, progress=lambda done, total: seen.append((done, total)))
    budget = step_budget(p)
    assert budget == (320_000 if make is scheduled_params else p.max_steps)
    assert {t for _, t in seen} == {budget}
    done = [d for d, _ in seen]
    assert done[0] == 0 and done[-1] == out.steps
    assert done == sorted(done) and len(set(done)) == len(done)
    # one report per chunk: every chunk but the last is PROGRESS_CHUNK_STEPS long
    assert all(b - a == PROGRESS_CHUNK_STEPS for a, b in zip(done, done[1:-1], strict=False))
    assert len(done) == 1 + -(-out.steps // PROGRESS_CHUNK_STEPS)
    _assert_identical(out, learn(paper_mdp, p, 1))


def test_plan_reports_progress_and_keeps_its_route(paper_map: SurveyMap) -> None:
    seen: list[tuple[int, int]] = []
    with_bar = plan(paper_map, method="paper", seed=4, progress=lambda d, t: seen.append((d, t)))
    quiet = plan(paper_map, method="paper", seed=4)
    assert with_bar.route.cells == quiet.route.cells and with_bar.route.reward == quiet.route.reward
    whole = learn(PatrolMDP.from_map(paper_map), paper_params(), 4)  # one call, no chunks
    assert with_bar.route.iterations == quiet.route.iterations == whole.steps
    assert with_bar.route.reward == whole.reward
    assert len(seen) >= 5 and seen[-1][0] == whole.steps


def test_bad_chunk_length_is_refused(paper_mdp: PatrolMDP) -> None:
    with pytest.raises(ValueError, match="chunk_steps=0"):
        learn(paper_mdp, replace(paper_params(), max_steps=1000), 0, chunk_steps=0)
