"""The Gymnasium environment."""

from __future__ import annotations

import warnings

import pytest
from gymnasium.utils.env_checker import check_env

from mavsurv.planning.env import PatrolEnv, episode_return
from mavsurv.planning.mdp import optimum
from mavsurv.survey.survey_map import SurveyMap


@pytest.mark.parametrize("render_mode", [None, "ansi"])
def test_check_env_passes(paper_map: SurveyMap, render_mode: str | None) -> None:
    env = PatrolEnv(paper_map, render_mode=render_mode)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # check_env can only try other render modes on envs made by gymnasium.make
        warnings.filterwarnings("ignore", message=".*not having a spec")
        check_env(env)


def test_optimal_actions_earn_42_and_end_at_destination(paper_map: SurveyMap) -> None:
    env = PatrolEnv(paper_map)
    actions = list(optimum(env.mdp).actions)
    assert episode_return(env, actions) == pytest.approx(42.0)
    env.reset()
    for a in actions[:-1]:
        _, _, term, trunc, info = env.step(a)
        assert not term and not trunc
    obs, r, term, trunc, info = env.step(actions[-1])
    assert term and not trunc and info["reason"] == "destination" and obs == env.terminal_state
    assert r == pytest.approx(28.7)
    with pytest.raises(RuntimeError):
        env.step(0)


def test_off_map_move_ends_with_zero(paper_map: SurveyMap) -> None:
    env = PatrolEnv(paper_map)
    obs, info = env.reset(seed=1)
    assert info == {"cell": (0, 2), "mask": 0, "t": 0} and obs == env.mdp.initial_state
    _, r, term, _, info = env.step(5)  # "down" = south, off the grid from row 0
    assert term and r == 0.0 and info["reason"] == "blocked"


def test_horizon_ends_the_episode(paper_map: SurveyMap) -> None:
    env = PatrolEnv(paper_map)
    env.reset()
    steps = 0
    term = False
    while not term:
        _, _, term, _, info = env.step(1 if steps % 2 == 0 else 5)  # up, down, ... never at the end
        steps += 1
    assert steps == 30 and info["reason"] == "horizon"


def test_render_ansi(paper_map: SurveyMap) -> None:
    env = PatrolEnv(paper_map, render_mode="ansi")
    env.reset()
    pic = env.render()
    assert pic is not None
    rows = pic.splitlines()
    assert len(rows) == 6 and rows[-1] == "E.D..."  # row 0 at the bottom: end, -, drone on start
    assert rows[1] == ".T...T"
    for a in optimum(env.mdp).actions:
        env.step(a)
    final = env.render()
    assert final is not None and final.splitlines()[-1] == "D.S..." and ".t...t" in final
