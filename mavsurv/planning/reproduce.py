"""Reproduce the paper's Table II: many seeded trials of each method, in parallel.

Trials run on a thread pool: the numba kernel releases the GIL
(``nogil=True``), so threads use every core without process start-up or
pickling, and the read-only MDP arrays are shared.  Trial ``i`` uses the same
seed for every method (common random numbers), derived from ``seed`` and ``i``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
from mavsurv.planning.planner import default_params
from mavsurv.planning.trials import TrialSet, run_trial_sets, trial_seed, worker_count
from mavsurv.survey.survey_map import SurveyMap

#: The paper's published figures (Table II and Sec. IV-B).
PAPER_TABLE_II: dict[str, dict[str, float]] = {
    "paper": {"c_lr": 0.891, "c_avg": 4.928, "c_std": 5.051, "mean_reward": 39.0,
              "std_reward": 2.82, "mean_iterations": 250_853, "std_iterations": 21_000},
    "scheduled": {"mean_reward": 38.7, "std_reward": 4.12, "mean_iterations": 320_000},
    "optimum": {"reward": 42.0},
}
OPTIMUM_TOL = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class MethodStats:
    """Table II figures of one method over all trials (std with ddof=1)."""

    method: str
    trials: int
    mean_reward: float
    std_reward: float
    mean_iterations: float
    std_iterations: float
    share_optimal: float
    n_capped: int
    rewards: tuple[float, ...] = field(repr=False)
    iterations: tuple[int, ...] = field(repr=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class ReproduceResult:
    """Our Table II beside the paper's.

    ``seeds`` are the evaluation trials' seeds (trial ``i`` of every method uses
    ``seeds[i]``); ``tune_seeds`` those of every Nelder-Mead evaluation (empty
    without tuning).  ``tune_converged`` is None without tuning, else whether
    Nelder-Mead met its tolerances before its budget of ``tune_max_evaluations``.
    """

    map_name: str
    trials: int
    seed: int
    optimum: float
    methods: dict[str, MethodStats]
    tuned: tuple[float, float, float] | None
    tune_evaluations: int
    wall_s: float
    workers: int
    tune_converged: bool | None = None
    tune_max_evaluations: int = 0
    tune_trials_per_eval: int = 0
    seeds: tuple[int, ...] = field(default=(), repr=False)
    tune_seeds: tuple[int, ...] = field(default=(), repr=False)
    paper: dict[str, dict[str, float]] = field(default_factory=lambda: PAPER_TABLE_II)

    @property
    def tune_seeds_disjoint(self) -> bool:
        """No tuning trial shares a seed with an evaluation trial."""
        return not set(self.seeds) & set(self.tune_seeds)

    def tune_summary(self) -> str | None:
        """One sentence on the tuning run, or None without tuning."""
        if self.tuned is None:
            return None
        how = ("converged within its tolerances (0.001)" if self.tune_converged
               else f"stopped at its budget of {self.tune_max_evaluations} evaluations without converging")
        seeds = ("disjoint from" if self.tune_seeds_disjoint else "SHARED with")
        return (f"C_lr, C_avg, C_std tuned by Nelder-Mead: {self.tune_evaluations} evaluations of "
                f"{self.tune_trials_per_eval} trials; {how}; its {len(self.tune_seeds)} trial seeds are "
                f"{seeds} the {len(self.seeds)} evaluation seeds.")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict (no per-trial lists)."""
        return {
            "map": self.map_name, "trials": self.trials, "seed": self.seed, "optimum": self.optimum,
            "wall_s": self.wall_s, "workers": self.workers,
            "tuned": None if self.tuned is None else dict(zip(("c_lr", "c_avg", "c_std"), self.tuned, strict=True)),
            "tune_evaluations": self.tune_evaluations,
            "tune": None if self.tuned is None else {
                "converged": self.tune_converged, "evaluations": self.tune_evaluations,
                "max_evaluations": self.tune_max_evaluations, "trials_per_eval": self.tune_trials_per_eval,
                "seeds_disjoint_from_evaluation": self.tune_seeds_disjoint,
            },
            "methods": {
                k: {"mean_reward": v.mean_reward, "std_reward": _nan_none(v.std_reward),
                    "mean_iterations": v.mean_iterations, "std_iterations": _nan_none(v.std_iterations),
                    "share_optimal": v.share_optimal, "trials": v.trials, "capped": v.n_capped}
                for k, v in self.methods.items()
            },
            "paper": self.paper,
        }

    def to_markdown(self) -> str:
        """Table II layout: the paper's columns beside ours."""
        pp, ps = self.paper["paper"], self.paper["scheduled"]
        ours = self.methods
        c_lr, c_avg, c_std = self.tuned or (pp["c_lr"], pp["c_avg"], pp["c_std"])
        cols = ["Property", "Paper: proposed", "Ours: paper"]
        cols += ["Paper: Junell et al.", "Ours: scheduled"] if "scheduled" in ours else []
        cols += [f"Ours: {k}" for k in ours if k not in ("paper", "scheduled")]

        def cell(method: str, key: str, fmt: str) -> str:
            st = ours.get(method)
            return "-" if st is None else format(getattr(st, key), fmt)

        extra = [k for k in ours if k not in ("paper", "scheduled")]

        def row(name: str, paper_p: str, key: str, paper_s: str, fmt: str) -> str:
            vals = [name, paper_p, cell("paper", key, fmt)]
            if "scheduled" in ours:
                vals += [paper_s, cell("scheduled", key, fmt)]
            vals += [cell(k, key, fmt) for k in extra]
            return "| " + " | ".join(vals) + " |"

        n_rest = len(cols) - 3
        lines = [
            f"Table II on `{self.map_name}`: {self.trials} trials per method, seed {self.seed}, "
            f"exact optimum {self.optimum:.1f} (paper: {self.paper['optimum']['reward']:.1f}).",
            "",
            "| " + " | ".join(cols) + " |",
            "|" + "---|" * len(cols),
            "| Learning rate coefficient, C_lr | 0.891 | " + f"{c_lr:.3f}" + " | -" * n_rest + " |",
            "| Convergence criterion for average, C_avg (%) | 4.928 | " + f"{c_avg:.3f}" + " | -" * n_rest + " |",
            "| Convergence criterion for std, C_std (%) | 5.051 | " + f"{c_std:.3f}" + " | -" * n_rest + " |",
            row(f"Average reward ({self.trials} trials)", f"{pp['mean_reward']:.1f}", "mean_reward",
                f"{ps['mean_reward']:.1f}", ".2f"),
            row("Standard deviation of rewards", f"{pp['std_reward']:.2f}", "std_reward",
                f"{ps['std_reward']:.2f}", ".2f"),
            row("Average iterations until final convergence", f"{pp['mean_iterations']:,.0f}",
                "mean_iterations", f"{ps['mean_iterations']:,.0f}", ",.0f"),
            row("Standard deviation of iterations", "~21,000", "std_iterations", "0", ",.0f"),
            row("Share of trials at the optimum", "-", "share_optimal", "-", ".1%"),
        ]
        summary = self.tune_summary()
        if summary is not None:
            lines += ["", summary]
        lines += ["", f"Wall time {self.wall_s:.1f} s on {self.workers} worker thread(s)."]
        return "\n".join(lines) + "\n"


def reproduce(
    survey_map: SurveyMap,
    *,
    trials: int = 500,
    seed: int = 0,
    methods: Sequence[str] = ("paper", "scheduled", "improved"),
    workers: int | None = None,
    tune: bool = False,
    progress: Callable[[int, int], None] | None = None,
    tune_trials_per_eval: int = 40,
    tune_max_evaluations: int = 60,
) -> ReproduceResult:
    """Run ``trials`` seeded trials of each method and summarise them as Table II.

    Args:
        survey_map: the map (the paper's is ``missions/paper-6x6.yaml``).
        trials: trials per method (the paper: 500).
        seed: base seed; trial ``i`` uses :func:`trial_seed` (seed, i).
        methods: learning methods to run ("paper", "scheduled", "improved").
        workers: threads; None uses every core.
        tune: first tune (C_lr, C_avg, C_std) of "paper" by Nelder-Mead
            (:func:`mavsurv.planning.tune.tune`) and run "paper" with the result.
        progress: ``progress(done, total)`` over all trials (and tune evaluations).
        tune_trials_per_eval: trials per Nelder-Mead objective evaluation.
        tune_max_evaluations: Nelder-Mead evaluation budget.
    """
    if trials < 1:
        raise ValueError(f"trials={trials} not understood.")
    for m in methods:
        default_params(m)  # raises on an unknown method
    t0 = time.perf_counter()
    total = trials * len(methods) + (tune_max_evaluations if tune else 0)
    done = 0

    def tick(n: int = 1) -> None:
        nonlocal done
        done += n
        if progress is not None:
            progress(min(done, total), total)

    tuned: tuple[float, float, float] | None = None
    n_evals = 0
    converged: bool | None = None
    tune_seeds: tuple[int, ...] = ()
    if tune:
        from mavsurv.planning.tune import tune as run_tune  # here: scipy.optimize, 0.2 s of import, only for --tune

        tr = run_tune(survey_map, trials_per_eval=tune_trials_per_eval, seed=seed, workers=workers,
                      max_evaluations=tune_max_evaluations, progress=lambda d, t: tick())
        tuned, n_evals, converged, tune_seeds = tr.x, tr.n_evaluations, tr.converged, tr.seeds
        done = tune_max_evaluations  # the budget may not be used up
    seeds = [trial_seed(seed, i) for i in range(trials)]
    stats: dict[str, MethodStats] = {}
    mdps: dict[str, tuple[PatrolMDP, float]] = {}  # per invalid-move rule: the MDP and its optimum
    sets: list[TrialSet] = []
    for m in methods:
        params = default_params(m)
        if m == "paper" and tuned is not None:
            params = replace(params, c_lr=tuned[0], c_avg=tuned[1], c_std=tuned[2])
        if params.invalid_move not in mdps:
            mdp = PatrolMDP.from_map(survey_map, RewardParams(invalid_move=params.invalid_move))
            mdps[params.invalid_move] = (mdp, optimum(mdp).reward)
        sets.append((mdps[params.invalid_move][0], params, seeds))
    best = mdps[sets[0][1].invalid_move][1]
    # every method's trials on one pool: no worker waits between methods (same results in any order)
    for m, (_mdp, params, _s), (rewards, iters, capped) in zip(
            methods, sets, run_trial_sets(sets, workers=workers, progress=tick), strict=True):
        opt = mdps[params.invalid_move][1]
        r = np.asarray(rewards)
        it = np.asarray(iters, dtype=np.float64)
        stats[m] = MethodStats(
            method=m, trials=trials, mean_reward=float(r.mean()),
            std_reward=float(r.std(ddof=1)) if trials > 1 else math.nan,
            mean_iterations=float(it.mean()), std_iterations=float(it.std(ddof=1)) if trials > 1 else math.nan,
            share_optimal=float(np.mean(r >= opt - OPTIMUM_TOL)), n_capped=capped,
            rewards=tuple(float(x) for x in r), iterations=tuple(int(x) for x in iters),
        )
    return ReproduceResult(
        map_name=survey_map.name, trials=trials, seed=seed, optimum=best, methods=stats, tuned=tuned,
        tune_evaluations=n_evals, wall_s=time.perf_counter() - t0, workers=worker_count(workers),
        tune_converged=converged, tune_max_evaluations=tune_max_evaluations if tune else 0,
        tune_trials_per_eval=tune_trials_per_eval if tune else 0, seeds=tuple(seeds), tune_seeds=tune_seeds,
    )


def _nan_none(x: float) -> float | None:
    return None if math.isnan(x) else x
