"""Criteria (4) and (5) on a hand-made ΔV sequence, and the kernel agreeing with them."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from mavsurv.planning.convergence import converged, criteria_pct
from mavsurv.planning.learners import learn, paper_params
from mavsurv.planning.mdp import PatrolMDP


def test_criteria_on_a_hand_made_sequence() -> None:
    dv = [10.0, 8.0, 6.0, 4.0, 2.0, 2.0]
    avg, std = criteria_pct(dv, 3)
    assert math.isnan(avg[0]) and math.isnan(avg[1])
    # window [10, 8, 6]: mean 8, sample std 2, max 10
    assert avg[2] == pytest.approx(80.0)
    assert std[2] == pytest.approx(20.0)
    # window [4, 2, 2]: mean 8/3, sum of squared deviations 8/3, var 4/3; max over the phase is 10
    assert avg[5] == pytest.approx(100 * (8 / 3) / 10)
    assert std[5] == pytest.approx(100 * math.sqrt(4 / 3) / 10)
    # the max over the window instead: 4
    avg_w, std_w = criteria_pct(dv, 3, max_over="window")
    assert avg_w[5] == pytest.approx(100 * (8 / 3) / 4)
    assert std_w[5] == pytest.approx(100 * math.sqrt(4 / 3) / 4)
    # eq. 5 as printed (no square): the deviations sum to 0
    _, std_lit = criteria_pct(dv, 3, std_square=False)
    assert std_lit[5] == pytest.approx(0.0, abs=1e-6)


def test_converged_needs_both_criteria() -> None:
    assert converged(4.0, 5.0, 5.0, 5.0)
    assert not converged(4.0, 5.1, 5.0, 5.0)
    assert not converged(5.1, 1.0, 5.0, 5.0)
    assert not converged(math.nan, math.nan, 5.0, 5.0)


def test_kernel_history_matches_the_reference_criteria(paper_mdp: PatrolMDP) -> None:
    p = paper_params()
    out = learn(paper_mdp, p, seed=3)
    h = out.history
    assert h is not None and not out.capped
    starts = [it for it, _ in h.phase_starts] + [out.steps + 1]
    assert len(h.phase_starts) == 11
    for i in range(len(starts) - 1):
        sel = (h.dv_iterations > starts[i]) & (h.dv_iterations <= starts[i + 1])
        avg, std = criteria_pct(h.dv[sel], p.n_c_window)
        np.testing.assert_allclose(h.avg_pct[sel], avg, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(h.std_pct[sel], std, rtol=1e-7, atol=1e-7)
        # each phase ends at the first ΔV where both criteria hold
        ok = (avg <= p.c_avg) & (std <= p.c_std)
        assert ok[-1] and not ok[:-1].any()
    # the random-exploration ΔVs carry no criteria
    assert np.isnan(h.avg_pct[h.dv_iterations <= p.n_random]).all()


def test_window_counted_in_values_is_longer(paper_mdp: PatrolMDP) -> None:
    p = replace(paper_params(record_history=False), n_c_unit="values", n_c=40)
    assert p.n_c_window == 40
    assert learn(paper_mdp, p, seed=0).steps > 11 * 40 * 100
