"""The optimistic initial values are admissible: never below the exact optimal value."""

from __future__ import annotations

import numpy as np
import pytest

from mavsurv.planning.learners.bounds import initial_values
from mavsurv.planning.mdp import PatrolMDP, solve_exact
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap


@pytest.mark.parametrize("name", ["paper-6x6", "nofly-6x6", "harbour-8x8", "campus-10x10"])
@pytest.mark.parametrize("kind", ["bound", "constant"])
def test_bound_is_admissible_on_every_state(bundled_maps: dict[str, SurveyMap], name: str, kind: str) -> None:
    mdp = PatrolMDP.from_map(bundled_maps[name])
    u = initial_values(mdp, kind)
    for gamma in (1.0, 0.99):
        assert np.all(u >= solve_exact(mdp, gamma) - 1e-9)


def test_bound_is_admissible_on_random_maps() -> None:
    for seed in range(10):
        mdp = PatrolMDP.from_map(random_map(seed))
        assert np.all(initial_values(mdp, "bound") >= solve_exact(mdp, 1.0) - 1e-9)


def test_bound_is_tight_at_the_start_when_targets_lie_on_the_way(paper_mdp: PatrolMDP) -> None:
    u = initial_values(paper_mdp, "bound")[paper_mdp.initial_state]
    assert 42.0 <= u < 5.0 * 3 + 10.0 * 3  # tighter than the constant bound
