"""The patrol MDP: exhaustive encoding, model sanity, the exact optimum of the paper map."""

from __future__ import annotations

import numpy as np
import pytest

from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum, solve_exact
from mavsurv.survey.survey_map import SurveyMap


@pytest.mark.parametrize("name", ["paper-6x6", "nofly-6x6", "harbour-8x8"])
def test_encode_decode_roundtrip_every_state(bundled_maps: dict[str, SurveyMap], name: str) -> None:
    mdp = PatrolMDP.from_map(bundled_maps[name])
    seen = set()
    for s in range(mdp.n_states):
        cell, mask, t = mdp.decode(s)
        assert mdp.encode(cell, mask, t) == s
        seen.add((cell, mask, t))
    assert len(seen) == mdp.n_states == mdp.n_cells * mdp.n_masks * mdp.horizon


def test_decode_rejects_out_of_range(paper_mdp: PatrolMDP) -> None:
    with pytest.raises(ValueError):
        paper_mdp.decode(paper_mdp.n_states)
    with pytest.raises(ValueError):
        paper_mdp.encode((0, 0), paper_mdp.n_masks, 0)


def test_model_arrays_are_consistent(paper_mdp: PatrolMDP) -> None:
    ns, r, d = paper_mdp.next_state, paper_mdp.reward, paper_mdp.done
    assert ns.shape == r.shape == d.shape == (8640, 8)
    assert np.all((ns == -1) == d)  # the kernel relies on -1 exactly where the episode ends
    assert np.all(ns < paper_mdp.n_states)
    assert np.isfinite(r).all()
    # every non-terminal step advances the timestep by one
    s = np.nonzero(~d)
    t_from = s[0] // (paper_mdp.n_cells * paper_mdp.n_masks)
    t_to = ns[s] // (paper_mdp.n_cells * paper_mdp.n_masks)
    assert np.all(t_to == t_from + 1)


def test_paper_map_optimum_is_42_with_paper_target_rewards(paper_mdp: PatrolMDP) -> None:
    sol = optimum(paper_mdp)
    assert sol.reward == pytest.approx(42.0, abs=1e-9)
    # Fig. 6: targets at actions 3, 5, 9 (4.7, 4.5, 4.1), destination at 13 (30 - 1.3)
    rewards = []
    s = paper_mdp.initial_state
    for a in sol.actions:
        rewards.append(float(paper_mdp.reward[s, a]))
        s = int(paper_mdp.next_state[s, a])
    nonzero = [(i + 1, round(x, 6)) for i, x in enumerate(rewards) if x != 0.0]
    assert nonzero == [(3, 4.7), (5, 4.5), (9, 4.1), (13, 28.7)]
    assert sol.cells[-1] == (0, 0)


def test_discounted_optimal_policy_also_earns_42(paper_mdp: PatrolMDP) -> None:
    values = solve_exact(paper_mdp, gamma=0.99)
    _, total, _ = paper_mdp.rollout(values, gamma=0.99, greedy="q")
    assert total == pytest.approx(42.0, abs=1e-9)


def test_stay_variant_keeps_the_optimum(paper_map: SurveyMap) -> None:
    mdp = PatrolMDP.from_map(paper_map, RewardParams(invalid_move="stay"))
    assert optimum(mdp).reward == pytest.approx(42.0, abs=1e-9)


def test_too_many_states_is_a_map_error() -> None:
    from mavsurv.errors import MapError
    from mavsurv.survey.random_maps import random_map

    m = random_map(3, rows=30, cols=30, n_targets=12, max_no_fly=0, horizon=60)
    with pytest.raises(MapError, match="over its limit of") as exc:
        PatrolMDP.from_map(m)
    assert exc.value.field == "targets" and exc.value.exit_code == 2
