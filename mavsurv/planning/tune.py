"""Nelder-Mead tuning of the paper's (C_lr, C_avg, C_std) (Sec. III-D).

The objective is the mean greedy reward of the paper's method over
``trials_per_eval`` trials.  Every evaluation uses the same trial seeds
(common random numbers), so two parameter sets are compared on the same
random streams and the objective is a deterministic function of x.

Budget: the paper gives only the tolerance (0.001).  A full run to that
tolerance can take hundreds of evaluations, so ``max_evaluations`` caps it
(default 60; ``docs/paper-decisions.md``), and ``max_steps_per_trial`` caps
trials whose criteria are too strict to ever be met (e.g. C_avg near 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

from mavsurv.planning.learners.params import (
    PAPER_INITIAL_C_AVG,
    PAPER_INITIAL_C_LR,
    PAPER_INITIAL_C_STD,
    LearnerParams,
    paper_params,
)
from mavsurv.planning.mdp import PatrolMDP, RewardParams
from mavsurv.planning.trials import run_trials, trial_seed
from mavsurv.survey.survey_map import SurveyMap

C_LR_RANGE = (0.01, 0.999)

#: ``trials(mdp, params, seeds) -> (rewards, iterations, number capped)``, rewards in seed
#: order: how one objective evaluation runs its trials (default: :func:`run_trials` on threads;
#: ``mavsurv.sweep.cluster_trials.ClusterTrials`` runs them on a Dask cluster).
TrialFn = Callable[[PatrolMDP, LearnerParams, Sequence[int]], tuple[list[float], list[int], int]]


@dataclass(frozen=True, slots=True, kw_only=True)
class TuneEvaluation:
    """One objective evaluation."""

    x: tuple[float, float, float]
    mean_reward: float
    mean_iterations: float


@dataclass(frozen=True, slots=True, kw_only=True)
class TuneResult:
    """Result of :func:`tune`.

    Attributes:
        x: best (C_lr, C_avg, C_std) found.
        objective: mean greedy reward at ``x``.
        n_evaluations: objective evaluations run (distinct parameter sets).
        history: every evaluation in order.
        x0: the start point.
        converged: scipy reported convergence within the tolerances (not just the budget).
        seeds: the trial seeds every evaluation used (the "tune" stream of ``trial_seed``).
    """

    x: tuple[float, float, float]
    objective: float
    n_evaluations: int
    history: tuple[TuneEvaluation, ...]
    x0: tuple[float, float, float]
    converged: bool
    seeds: tuple[int, ...] = ()


def tune(
    survey_map: SurveyMap,
    *,
    trials_per_eval: int,
    seed: int,
    x0: tuple[float, float, float] = (PAPER_INITIAL_C_LR, PAPER_INITIAL_C_AVG, PAPER_INITIAL_C_STD),
    xatol: float = 0.001,
    fatol: float = 0.001,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    max_evaluations: int = 60,
    max_steps_per_trial: int = 4_000_000,
    base: LearnerParams | None = None,
    trials: TrialFn | None = None,
) -> TuneResult:
    """Tune (C_lr, C_avg, C_std) of the paper's method by Nelder-Mead.

    Args:
        survey_map: the map.
        trials_per_eval: trials per objective evaluation.
        seed: base seed of the trial seeds (shared by all evaluations; drawn from the
            tuning stream of :func:`~mavsurv.planning.trials.trial_seed`, disjoint from
            the evaluation seeds of ``reproduce``).
        x0: start point; default the paper's initial values (Table I: 0.85, 5.0, 5.0).
        xatol: Nelder-Mead tolerance on x (the paper: 0.001).
        fatol: Nelder-Mead tolerance on the objective.
        workers: threads per evaluation; None uses every core.
        progress: ``progress(evaluations done, max_evaluations)``.
        max_evaluations: evaluation budget (scipy's ``maxfev``).
        max_steps_per_trial: step cap of each trial during tuning.
        base: parameters the three tuned values replace (default :func:`paper_params`).
        trials: runs one evaluation's trials (see :data:`TrialFn`); default
            :func:`run_trials` on ``workers`` threads.  Any runner must return the rewards
            in seed order, so the objective does not depend on where trials ran.
    """
    if trials_per_eval < 1 or max_evaluations < 1:
        raise ValueError("trials_per_eval and max_evaluations must be >= 1.")
    params = replace(base or paper_params(), max_steps=max_steps_per_trial, record_history=False)
    mdp = PatrolMDP.from_map(survey_map, RewardParams(invalid_move=params.invalid_move))
    seeds = [trial_seed(seed, i, stream="tune") for i in range(trials_per_eval)]
    cache: dict[tuple[float, float, float], float] = {}
    history: list[TuneEvaluation] = []

    def objective(v: np.ndarray) -> float:
        x = (float(v[0]), float(v[1]), float(v[2]))
        if not (C_LR_RANGE[0] <= x[0] <= C_LR_RANGE[1]) or x[1] < 0.0 or x[2] < 0.0:
            return 1e9  # outside the feasible box: worse than any reward
        if x in cache:
            return -cache[x]
        p = replace(params, c_lr=x[0], c_avg=x[1], c_std=x[2])
        if trials is None:
            rewards, iters, _ = run_trials(mdp, p, seeds, workers=workers)
        else:
            rewards, iters, _ = trials(mdp, p, seeds)
        mean_r = float(np.mean(rewards))
        cache[x] = mean_r
        history.append(TuneEvaluation(x=x, mean_reward=mean_r, mean_iterations=float(np.mean(iters))))
        if progress is not None:
            progress(min(len(history), max_evaluations), max_evaluations)
        return -mean_r

    res = minimize(objective, np.asarray(x0, dtype=np.float64), method="Nelder-Mead",
                   options={"xatol": xatol, "fatol": fatol, "maxfev": max_evaluations})
    best = max(history, key=lambda e: e.mean_reward) if history else None
    if best is None:  # pragma: no cover - minimize always evaluates x0
        raise RuntimeError("Nelder-Mead made no evaluation")
    x_best = best.x
    if not all(math.isfinite(c) for c in x_best):  # pragma: no cover
        raise RuntimeError("Nelder-Mead returned non-finite parameters")
    return TuneResult(x=x_best, objective=best.mean_reward, n_evaluations=len(history),
                      history=tuple(history), x0=tuple(float(c) for c in x0),  # type: ignore[arg-type]
                      converged=bool(res.success), seeds=tuple(seeds))
