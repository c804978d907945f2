"""What a sweep job computes: the objective -> runner table.

Each :class:`Objective` names its methods, the metric a job reports (``value``:
a reward, or a loop length), what that is compared with (``reference``: the exact
optimum, or a lower bound) and a ``run`` function ``run(survey_map, map_sha256,
method, seed) -> Outcome``.  The engine knows nothing else about objectives, so a
new one plugs in with :func:`register_objective` (``route`` is registered here;
see ``docs/sweeps.md`` for how ``tour`` and ``patrol`` are added).

``route`` is the paper's problem: ``value`` is the greedy route's reward,
``reference`` the exact optimum (backward induction, solved once per worker and
map; the ``exact`` method solves it again in each job, so its time is its cost),
``gap`` is ``1 - value / reference``.  Learning methods run through
:func:`mavsurv.planning.trials.run_trials`, the trial runner of ``mavsurv
reproduce``, so a sweep row and a reproduce trial with the same seed agree.
For a length objective (``higher_is_better=False``) ``gap`` is ``value /
reference - 1``.  Either way 0 is best and a job is *optimal* when its gap is at
most :data:`OPTIMAL_TOL`.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import importlib.util
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from mavsurv.errors import InputError
from mavsurv.survey.survey_map import SurveyMap

#: A job whose gap is at most this is counted optimal (floating-point sums of equal rewards).
OPTIMAL_TOL = 1e-9

#: The route objective's methods (mavsurv.planning.planner.METHODS; a test checks they agree).
ROUTE_METHODS: tuple[str, ...] = ("improved", "paper", "scheduled", "exact")
#: The loop objectives' methods (mavsurv.planning.patrol.plan.LOOP_METHODS, when that package exists).
LOOP_METHODS: tuple[str, ...] = ("improved", "exact")
#: What ``value`` is for each loop objective (plan_loop's ``value``).
LOOP_METRICS = {"tour": "loop_length_m", "patrol": "worst_weighted_lag_s"}


@dataclass(frozen=True, slots=True, kw_only=True)
class Outcome:
    """What one job found.

    Attributes:
        value: reward (route) or loop length in metres (tour, patrol).
        reference: the exact optimum or a lower bound of ``value``.
        iterations: learner steps (0 for solvers).
    """

    value: float
    reference: float
    iterations: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Objective:
    """One objective of ``mavsurv sweep --objectives``.

    Attributes:
        name: the objective's name.
        methods: methods it offers.
        metric: what ``value`` is, e.g. ``"reward"`` or ``"loop_length_m"``.
        reference: what ``reference`` is, e.g. ``"optimum"`` or ``"lower_bound"``.
        higher_is_better: True for rewards, False for lengths.
        run: ``run(survey_map, map_sha256, method, seed) -> Outcome``; pure in its arguments.
        params: ``params(method)``: the parameters a method runs with (JSON-able), hashed into
            each row so a change of defaults shows.
        check: ``check(survey_map)`` raises :class:`~mavsurv.errors.InputError` for a map the
            objective cannot plan (e.g. too large); run on the client before a cluster starts.
    """

    name: str
    methods: tuple[str, ...]
    metric: str
    reference: str
    higher_is_better: bool
    run: Callable[[SurveyMap, str, str, int], Outcome]
    params: Callable[[str], dict[str, Any]]
    check: Callable[[SurveyMap], None] | None = None

    def gap(self, value: float, reference: float) -> float:
        """Relative distance from the reference; 0 is best, NaN when the reference is not positive."""
        if not (math.isfinite(value) and math.isfinite(reference) and reference > 0):
            return math.nan
        return 1.0 - value / reference if self.higher_is_better else value / reference - 1.0


OBJECTIVES: dict[str, Objective] = {}


def register_objective(obj: Objective) -> None:
    """Add (or replace) an objective in :data:`OBJECTIVES`."""
    OBJECTIVES[obj.name] = obj


def params_hash(params: dict[str, Any]) -> str:
    """First 12 hex digits of the SHA-256 of ``params`` as canonical JSON."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def check_methods(objectives: Sequence[str], methods: Sequence[str] | None) -> list[tuple[str, str]]:
    """(objective, method) pairs to run; None methods means every method of each objective.

    Raises:
        InputError: an unknown objective, or a method no chosen objective offers.
    """
    if not objectives:
        raise InputError("--objectives: none given")
    for o in objectives:
        if o not in OBJECTIVES:
            raise InputError(f"--objectives: {o!r} not understood (choose from {', '.join(OBJECTIVES)})")
    offered = [m for o in objectives for m in OBJECTIVES[o].methods]
    if methods is not None:
        if not methods:
            raise InputError("--methods: none given")
        for m in methods:
            if m not in offered:
                raise InputError(f"--methods: {m!r} not offered by objective(s) {', '.join(objectives)} "
                                 f"(choose from {', '.join(dict.fromkeys(offered))})")
    return [(o, m) for o in objectives for m in OBJECTIVES[o].methods if methods is None or m in methods]


# -- the route objective --------------------------------------------------------------------

_ROUTE_CACHE: dict[tuple[str, str], tuple[Any, float]] = {}
_CACHE_SIZE = 8


def route_model(survey_map: SurveyMap, map_sha256: str, invalid_move: str) -> tuple[Any, float]:
    """The MDP and its exact optimum, built once per worker process and map (a pure function of both)."""
    from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum

    key = (map_sha256, invalid_move)
    hit = _ROUTE_CACHE.get(key)
    if hit is None:
        mdp = PatrolMDP.from_map(survey_map, RewardParams(invalid_move=invalid_move))  # type: ignore[arg-type]
        hit = (mdp, float(optimum(mdp).reward))
        if len(_ROUTE_CACHE) >= _CACHE_SIZE:
            _ROUTE_CACHE.pop(next(iter(_ROUTE_CACHE)))
        _ROUTE_CACHE[key] = hit
    return hit


def _route_params(method: str) -> dict[str, Any]:
    if method == "exact":
        return {}
    from mavsurv.planning.planner import default_params

    return dataclasses.asdict(default_params(method))


def _run_route(survey_map: SurveyMap, map_sha256: str, method: str, seed: int) -> Outcome:
    from mavsurv.planning.planner import default_params
    from mavsurv.planning.trials import run_trials

    if method == "exact":
        from mavsurv.planning.mdp import optimum

        mdp, best = route_model(survey_map, map_sha256, "end")
        value = float(optimum(mdp).reward)  # solved again: solving is this method's cost per job
        return Outcome(value=value, reference=best, iterations=0)
    params = default_params(method)
    mdp, best = route_model(survey_map, map_sha256, params.invalid_move)
    rewards, iters, _ = run_trials(mdp, params, [seed], workers=1)
    return Outcome(value=float(rewards[0]), reference=best, iterations=int(iters[0]))


def _check_route(survey_map: SurveyMap) -> None:
    from mavsurv.planning.limits import check_size

    check_size(survey_map)


register_objective(Objective(
    name="route", methods=ROUTE_METHODS, metric="reward", reference="optimum", higher_is_better=True,
    run=_run_route, params=_route_params, check=_check_route,
))


# -- the loop objectives (tour, patrol) -----------------------------------------------------


def _run_loop(objective: str, survey_map: SurveyMap, map_sha256: str, method: str, seed: int) -> Outcome:
    # imported by name: the package may be absent (then these objectives are not registered)
    plan_loop: Any = importlib.import_module("mavsurv.planning.patrol.plan").plan_loop
    res = plan_loop(survey_map, objective=objective, method=method, seed=seed)
    return Outcome(value=float(res.value), reference=float(res.lower_bound),
                   iterations=int(res.stats.get("trials", 0)))


def _loop_params(objective: str, method: str) -> dict[str, Any]:
    return {"objective": objective, "method": method, "speed_m_s": 5.0, "hold_s": 5.0}


def _register_loop_objectives() -> None:
    """Register ``tour`` and ``patrol`` when :mod:`mavsurv.planning.patrol` is present.

    Its ``plan_loop`` returns the loop's value (metres for tour, seconds of worst weighted
    time lag for patrol) and a proven lower bound, so a row's gap is ``value / bound - 1``.
    """
    if importlib.util.find_spec("mavsurv.planning.patrol") is None:
        return
    for name, metric in LOOP_METRICS.items():
        register_objective(Objective(
            name=name, methods=LOOP_METHODS, metric=metric, reference="lower_bound", higher_is_better=False,
            run=functools.partial(_run_loop, name), params=functools.partial(_loop_params, name),
        ))


_register_loop_objectives()
