"""Plan a patrol route over a survey map: the public entry point of the planner.

>>> from mavsurv.survey.survey_map import SurveyMap
>>> res = plan(SurveyMap.from_yaml("missions/paper-6x6.yaml"), method="exact")  # doctest: +SKIP
>>> res.route.reward                                                              # doctest: +SKIP
42.0

Methods (``METHODS``):

* ``"improved"`` (default): learns from greedy trials with Bellman-optimality
  backups over the known afterstate model, from an admissible optimistic value
  table, and stops when a greedy trial changes no value (see
  ``docs/ablation.md``).  It never calls the DP solver to choose its route.
* ``"paper"``: Lee & Cha (2020)'s method, literally (``docs/paper-decisions.md``).
* ``"scheduled"``: the scheduled ε-greedy baseline of Junell et al.
* ``"exact"``: the exact optimum by backward induction (no learning).

``optimal_reward`` of every result is the exact DP optimum, for reference only.

With ``smooth=True`` (the default) the route is straightened among the routes
of equal reward (:mod:`mavsurv.planning.smoothing`); its reward is checked against
the learned route's and the learned route is kept should they ever differ.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mavsurv.planning.convergence import LearnHistory
from mavsurv.planning.learners.params import LearnerParams, improved_params, paper_params, scheduled_params
from mavsurv.planning.learners.run import learn
from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
from mavsurv.planning.route import Route
from mavsurv.planning.smoothing import cells_to_actions, dedupe_stays, smooth_cells, timed_cells
from mavsurv.survey.grid import KING_MOVES, Cell, move_allowed
from mavsurv.survey.survey_map import SurveyMap

__all__ = ["METHODS", "LearnHistory", "PlanResult", "actions_to_cells", "default_params", "plan"]

METHODS: tuple[str, ...] = ("improved", "paper", "scheduled", "exact")

_DEFAULTS: dict[str, Callable[..., LearnerParams]] = {
    "improved": improved_params, "paper": paper_params, "scheduled": scheduled_params,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanResult:
    """A planned route and how it was learned.

    Attributes:
        route: the greedy route (method, seed, reward, optimal_reward, iterations filled).
        history: the ΔV history of the run; None for "exact".
        params: the learner parameters used; None for "exact".
        capped: the learner hit ``max_steps`` before its stop criterion.
    """

    route: Route
    history: LearnHistory | None
    params: LearnerParams | None = None
    capped: bool = False


def default_params(method: str, **overrides: Any) -> LearnerParams:
    """The default :class:`LearnerParams` of a learning method."""
    if method not in _DEFAULTS:
        raise ValueError(f"method={method!r} not understood (learning methods: {', '.join(_DEFAULTS)}).")
    return _DEFAULTS[method](**overrides)


def actions_to_cells(survey_map: SurveyMap, actions: tuple[int, ...] | list[int]) -> tuple[Cell, ...]:
    """Cells flown by an action sequence from the start.

    A blocked move (off the map or into a no-fly cell) is not flown: with
    ``invalid_move="end"`` it ends the episode where the drone is, with "stay"
    the drone holds position, and a held cell is not repeated in the route.
    """
    g = survey_map.grid
    cells = [survey_map.start]
    for a in actions:
        r, c = cells[-1]
        dr, dc = KING_MOVES[a]
        if move_allowed(g, survey_map.no_fly, (r, c), (dr, dc)):
            cells.append((r + dr, c + dc))
    return tuple(cells)


def plan(
    survey_map: SurveyMap,
    *,
    method: str = "improved",
    seed: int = 0,
    params: object | None = None,
    progress: Callable[[int, int], None] | None = None,
    smooth: bool = True,
) -> PlanResult:
    """Learn (or solve) a route over ``survey_map``.

    Args:
        survey_map: the map.
        method: one of :data:`METHODS`.
        seed: seed of the learner's random number generator; same seed, same route.
        params: a :class:`LearnerParams` replacing the method's defaults (learning
            methods only).
        progress: called as ``progress(done, total)``; the kernel runs in one call,
            so it reports (0, 1) before and (1, 1) after learning.
        smooth: fly the straightest route of the same reward events (same
            reward, same targets at the same action indices); reward and
            iterations reported are those of the learned route.

    Returns:
        The :class:`PlanResult`.

    Raises:
        ValueError: an unknown method or params of the wrong type.
    """
    if method not in METHODS:
        raise ValueError(f"method={method!r} not understood (choose from {', '.join(METHODS)}).")
    if params is not None and not isinstance(params, LearnerParams):
        raise ValueError(f"params of type {type(params).__name__} not understood.")
    if progress is not None:
        progress(0, 1)
    if method == "exact":
        mdp = PatrolMDP.from_map(survey_map)
        sol = optimum(mdp)
        cells, smoothed = _flown_cells(mdp, sol.actions, smooth)
        route = Route(survey_map=survey_map, cells=cells, method="exact", seed=seed,
                      reward=sol.reward, optimal_reward=sol.reward, iterations=0,
                      extra={"smoothed": smoothed})
        result = PlanResult(route=route, history=None)
    else:
        lp = params if isinstance(params, LearnerParams) else default_params(method)
        mdp = PatrolMDP.from_map(survey_map, RewardParams(invalid_move=lp.invalid_move))
        out = learn(mdp, lp, seed)
        best = optimum(mdp).reward
        cells, smoothed = _flown_cells(mdp, out.actions, smooth)
        route = Route(
            survey_map=survey_map, cells=cells, method=method,
            seed=seed, reward=out.reward, optimal_reward=best, iterations=out.steps,
            extra={"phases_run": out.phases_run, "capped": out.capped, "smoothed": smoothed},
        )
        result = PlanResult(route=route, history=out.history, params=lp, capped=out.capped)
    if progress is not None:
        progress(1, 1)
    return result


def _flown_cells(mdp: PatrolMDP, actions: tuple[int, ...], smooth: bool) -> tuple[tuple[Cell, ...], bool]:
    """Route cells of ``actions``, straightened when ``smooth`` and the reward is unchanged.

    Returns:
        The cells (held steps not repeated) and whether they are the smoothed ones.
    """
    smap = mdp.survey_map
    timed = timed_cells(smap, actions, mdp.rewards.invalid_move)
    if not smooth:
        return dedupe_stays(timed), False
    straight = smooth_cells(smap, timed)
    # Smoothing keeps every reward event at its action index, so the two sums are
    # equal term by term; should that ever fail, the learned route is flown.
    same = mdp.evaluate_actions(list(cells_to_actions(smap, straight))) == mdp.evaluate_actions(
        list(cells_to_actions(smap, timed)))
    return dedupe_stays(straight if same else timed), same
