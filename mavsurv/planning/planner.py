"""Plan a patrol route over a survey map: the public entry point of the planner.

>>> from mavsurv.survey.survey_map import SurveyMap
>>> res = plan(SurveyMap.from_yaml("missions/paper-6x6.yaml"), method="exact")  # doctest: +SKIP
>>> res.route.reward                                                              # doctest: +SKIP
42.0

Methods (``METHODS``):

* ``"improved"`` (default): RTDP (:mod:`mavsurv.planning.learners.rtdp`), greedy
  trials with Bellman-optimality backups over the known afterstate model, from the
  admissible relaxation bound, stopped when a greedy trial changes no value, which
  proves the route optimal (``docs/ablation.md``).  It never calls the DP solver to
  choose its route; only when it is capped does the plan fall back to the DP
  (``source="fallback-exact"``, and the result says so).
* ``"paper"``: Lee & Cha (2020)'s method, literally (``docs/paper-decisions.md``).
* ``"scheduled"``: the scheduled ε-greedy baseline of Junell et al.
* ``"exact"``: the exact optimum by backward induction (no learning).

Every result names what produced its value (``source``), a valid upper bound of the
optimum (``bound``: the DP optimum where the DP ran, for reference with ``paper`` and
``scheduled``; the learner's certificate otherwise) and its ``problems``: a capped or
unconverged learner, a route that misses the end.  Callers refuse a result with
problems (:meth:`PlanResult.require_usable`) unless told to keep it, and build no
mission from a route that does not reach the end.

With ``smooth=True`` (the default) the route is straightened among the routes
of equal reward (:mod:`mavsurv.planning.smoothing`); its reward is checked against
the learned route's and the learned route is kept should they ever differ.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from mavsurv.errors import MavsurvError
from mavsurv.planning.convergence import LearnHistory
from mavsurv.planning.learners.params import LearnerParams, improved_params, paper_params, scheduled_params
from mavsurv.planning.learners.run import PROGRESS_CHUNK_STEPS, learn, learn_relaxed
from mavsurv.planning.limits import MAX_STATES
from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
from mavsurv.planning.route import Route
from mavsurv.planning.smoothing import cells_to_actions, dedupe_stays, smooth_cells, timed_cells
from mavsurv.survey.grid import KING_MOVES, Cell, move_allowed
from mavsurv.survey.survey_map import SurveyMap

__all__ = ["METHODS", "SOURCES", "LearnHistory", "PlanResult", "PlanShortfall", "actions_to_cells",
           "default_params", "plan"]

METHODS: tuple[str, ...] = ("improved", "paper", "scheduled", "exact")

_DEFAULTS: dict[str, Callable[..., LearnerParams]] = {
    "improved": improved_params, "paper": paper_params, "scheduled": scheduled_params,
}


#: What produced a plan's value (``PlanResult.source``).
SOURCES: tuple[str, ...] = ("learner", "fallback-exact", "exact")


class PlanShortfall(MavsurvError):
    """A plan that is capped, unconverged or does not reach the end, refused: exit code 1."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanResult:
    """A planned route, how it was learned, what produced its value and how far from optimal it can be.

    Attributes:
        route: the greedy route (method, seed, reward, optimal_reward, iterations filled).
        history: the ΔV history of the run; None for "exact".
        params: the learner parameters used; None for "exact".
        capped: the learner hit ``max_steps`` before its stop criterion.
        source: what produced the route's value: "learner", "fallback-exact" (the
            learner was capped and the exact DP replaced its route) or "exact".
        bound: a valid upper bound of the optimal reward (the DP optimum when DP ran,
            the learner's certificate ``V(s0)`` otherwise).
        bound_source: what the bound is: "dynamic programming", "learned values"
            (the RTDP learner's ``V(s0)``, an upper bound by admissibility).
        proven_optimal: the route's reward is proven to equal the optimum.
        problems: the learner's shortfalls that reach the plan, one sentence each
            (capped, not converged, the route misses the end); empty when usable.
        notes: what the planner did about a shortfall (e.g. the fallback), one sentence each.
    """

    route: Route
    history: LearnHistory | None
    params: LearnerParams | None = None
    capped: bool = False
    source: str = "learner"
    bound: float = math.nan
    bound_source: str = ""
    proven_optimal: bool = False
    problems: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"source={self.source!r} not understood.")
        if math.isfinite(self.bound) and self.route.reward > self.bound + 1e-9:
            raise AssertionError(f"internal error: reward {self.route.reward} above its upper bound {self.bound}")

    @property
    def usable(self) -> bool:
        """No shortfall: the plan may be flown and the command exits 0."""
        return not self.problems

    @property
    def gap_bound(self) -> float:
        """``1 - reward / bound``: how far below the optimum the reward can be at most."""
        if not (math.isfinite(self.bound) and self.bound > 0):
            return math.nan
        # no clamp: __post_init__ refuses a reward above its bound (beyond float rounding)
        return 0.0 if self.proven_optimal else 1.0 - self.route.reward / self.bound

    def shortfall(self) -> str:
        """The problems as one sentence (empty when usable)."""
        if not self.problems:
            return ""
        smap = self.route.survey_map
        gap = self.gap_bound
        worth = (f"reward {self.route.reward:.2f}, upper bound {self.bound:.2f} ({self.bound_source}), "
                 f"up to {gap * 100:.2f} % below the optimum" if math.isfinite(gap) else
                 f"reward {self.route.reward:.2f}")
        return f"{smap.name}: {self.route.method}: {'; '.join(self.problems)} ({worth})"

    def require_usable(self, *, allow_partial: bool = False, hint: str = "refused") -> None:
        """Raise :class:`PlanShortfall` (one line, exit 1, ``hint`` last) unless usable or ``allow_partial``.

        A route that does not reach the end is never usable for a mission (see
        :attr:`mission_ok`), ``allow_partial`` or not; callers that build a
        mission check that too.
        """
        if self.problems and not allow_partial:
            raise PlanShortfall(f"{self.shortfall()}; {hint}")

    @property
    def mission_ok(self) -> bool:
        """A mission may be built: the route lands at the planned end."""
        return self.route.reaches_end

    def summary(self) -> dict[str, Any]:
        """The provenance keys of ``plan --json`` and ``route.json``'s ``extra``."""
        return {
            "value_source": self.source, "upper_bound": _finite(self.bound), "bound_source": self.bound_source,
            "proven_optimal": self.proven_optimal, "gap_bound": _finite(self.gap_bound),
            "problems": list(self.problems), "notes": list(self.notes),
        }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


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
    fallback: bool = True,
) -> PlanResult:
    """Learn (or solve) a route over ``survey_map``, and say what produced it.

    Args:
        survey_map: the map.
        method: one of :data:`METHODS`.
        seed: seed of the learner's random number generator; same seed, same route.
        params: a :class:`LearnerParams` replacing the method's defaults (learning
            methods only).
        progress: called as ``progress(done, total)`` after each chunk of the learner:
            backups done against the cap for the improved (RTDP) learner, steps done
            against the budget (:func:`~mavsurv.planning.learners.run.step_budget`: the
            schedule of ``scheduled``, the cap of ``paper``) for the others; (0, 1) and
            (1, 1) around ``exact``.
        smooth: fly the straightest route of the same reward events (same
            reward, same targets at the same action indices); reward and
            iterations reported are those of the learned route.
        fallback: when the improved learner is capped and the exact DP fits the
            memory limit, fly the DP's route instead (``source="fallback-exact"``).

    Returns:
        The :class:`PlanResult`; its ``problems`` list what keeps it from being flown.

    Raises:
        ValueError: an unknown method or params of the wrong type.
    """
    if method not in METHODS:
        raise ValueError(f"method={method!r} not understood (choose from {', '.join(METHODS)}).")
    if params is not None and not isinstance(params, LearnerParams):
        raise ValueError(f"params of type {type(params).__name__} not understood.")
    if method == "exact":
        if progress is not None:
            progress(0, 1)
        result = _exact(PatrolMDP.from_map(survey_map), survey_map, "exact", seed, smooth, {})
        if progress is not None:
            progress(1, 1)
        return _with_end_check(result)
    lp = params if isinstance(params, LearnerParams) else default_params(method)
    mdp = PatrolMDP.from_map(survey_map, RewardParams(invalid_move=lp.invalid_move))
    if lp.init == "relaxed":
        out = learn_relaxed(mdp, lp, seed, progress)
    else:  # in chunks of steps, so progress moves; bit-identical to one call (tests/planning/test_chunked.py)
        out = learn(mdp, lp, seed, progress=progress, chunk_steps=PROGRESS_CHUNK_STEPS)
    extra: dict[str, Any] = {"phases_run": out.phases_run, "capped": out.capped}
    cap = f"stopped at its cap of {lp.max_steps:,} iterations before converging"
    if out.rtdp is not None:
        extra.update(trials=out.rtdp.trials, start_bound=out.rtdp.start_bound)
    if out.capped and method == "improved" and fallback and mdp.n_states <= MAX_STATES:
        learner = {"reward": out.reward, "iterations": out.steps, "upper_bound": _finite(
            out.rtdp.upper_bound if out.rtdp is not None else math.nan)}
        note = (f"the learner {cap} (reward {out.reward:.2f}); the route is the exact optimum by "
                "dynamic programming (fallback-exact)")
        res = _exact(mdp, survey_map, method, seed, smooth, {**extra, "learner": learner})
        return _with_end_check(replace(res, source="fallback-exact", history=out.history, params=lp,
                                       capped=True, notes=(note,)))
    cells, smoothed = _flown_cells(mdp, out.actions, smooth)
    problems: tuple[str, ...] = ()
    if out.rtdp is not None and not out.capped:  # a residual-free trial: proven optimal, no DP needed
        best, bound, source, proven = out.reward, out.rtdp.upper_bound, "learned values (residual-free trial)", True
    elif out.rtdp is not None:  # capped without a fallback: the learned V(s0) still bounds the optimum
        best, bound, source, proven = math.nan, out.rtdp.upper_bound, "learned values (admissible)", False
        problems = (f"the learner {cap}",)
    else:  # the kernel's methods: the DP optimum as the yardstick
        best = optimum(mdp).reward
        bound, source, proven = best, "dynamic programming", out.reward == best
        if out.capped:
            problems = (f"the learner {cap}",)
    route = Route(
        survey_map=survey_map, cells=cells, method=method, seed=seed, reward=out.reward,
        optimal_reward=best, iterations=out.steps, extra={**extra, "smoothed": smoothed},
    )
    return _with_end_check(PlanResult(route=route, history=out.history, params=lp, capped=out.capped,
                                      source="learner", bound=bound, bound_source=source,
                                      proven_optimal=proven, problems=problems))


def _exact(mdp: PatrolMDP, survey_map: SurveyMap, method: str, seed: int, smooth: bool,
           extra: dict[str, Any]) -> PlanResult:
    """The DP optimum's route as a :class:`PlanResult` (``source="exact"``)."""
    sol = optimum(mdp)
    cells, smoothed = _flown_cells(mdp, sol.actions, smooth)
    route = Route(survey_map=survey_map, cells=cells, method=method, seed=seed, reward=sol.reward,
                  optimal_reward=sol.reward, iterations=int(extra.get("learner", {}).get("iterations", 0)),
                  extra={**extra, "smoothed": smoothed})
    return PlanResult(route=route, history=None, source="exact", bound=sol.reward,
                      bound_source="dynamic programming", proven_optimal=True)


def _with_end_check(result: PlanResult) -> PlanResult:
    """Add the problem of a route that does not land at the map's end."""
    route = result.route
    if route.reaches_end:
        return result
    end = route.survey_map.end
    why = " (the optimum does not: within the horizon, landing there earns less)" if result.proven_optimal else ""
    problem = f"the route does not reach the end cell [{end[0]},{end[1]}]{why}"
    return replace(result, problems=(*result.problems, problem))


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
