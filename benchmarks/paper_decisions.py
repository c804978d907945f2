"""Measured effect of each reading of the paper's ambiguities (docs/paper-decisions.md).

For every decision, runs the paper's method on the paper map with our choice
and with each alternative (all else at our defaults), ``--trials`` seeded
trials each (the same trial seeds for every variant), and prints a Markdown
table: mean ± std reward, share of trials at the optimum 42.0, mean steps.

    python benchmarks/paper_decisions.py [--trials 200]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from mavsurv.planning.learners.params import (
    PAPER_INITIAL_C_AVG,
    PAPER_INITIAL_C_LR,
    PAPER_INITIAL_C_LR_TEXT,
    PAPER_INITIAL_C_STD,
    LearnerParams,
    paper_params,
    scheduled_params,
)
from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
from mavsurv.planning.trials import run_trials, trial_seed
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[1]
CAP = 6_000_000


def decisions() -> list[tuple[str, list[tuple[str, LearnerParams]]]]:
    """(decision, [(label, params), ...]); the first entry of each is our choice."""
    p = paper_params(max_steps=CAP)
    s = scheduled_params(max_steps=CAP)
    return [
        ("ε direction", [("ε = P(greedy), 0 → 1 (ours)", p),
                         ("ε = P(random), 0 → 1", replace(p, epsilon_meaning="random"))]),
        ("N_c unit", [("2000 steps = 20 ΔV values (ours)", p),
                      ("2000 ΔV values", replace(p, n_c_unit="values"))]),
        ("off-map move", [("ends the episode, reward 0 (ours)", p),
                          ("drone stays, episode goes on", replace(p, invalid_move="stay"))]),
        ("eq. 5 square", [("squared deviations (ours)", p),
                          ("as printed, unsquared", replace(p, std_square=False))]),
        ("greedy compares", [("r + γV(s') (ours)", p), ("V(s') only", replace(p, greedy="v"))]),
        ("N_s counts from", [("0: first α = 1 (ours)", p), ("1: first α = C_lr", replace(p, visits_from=1))]),
        ("ε = 1.0 phase", [("learned, with its own convergence (ours)", p),
                           ("not run: stop after ε = 0.9", replace(p, learn_last_phase=False))]),
        ("max_j ΔV over", [("the phase so far (ours)", p), ("the last N_c values", replace(p, dv_max_over="window"))]),
        ("ΔV computation", [("Σ_s abs(V_end − V_start) per batch (ours)", p),
                            ("Σ abs(change) of every update", replace(p, dv_mode="update_sum"))]),
        ("N_R random steps", [("update V (ours)", p), ("do not update V", replace(p, learn_random_steps=False))]),
        ("greedy ties", [("random (ours)", p), ("first action", replace(p, tie_break="first"))]),
        ("N_s reset", [("at each phase (ours)", p), ("never", replace(p, reset_visits_each_phase=False))]),
        ("C_lr, C_avg, C_std for the 500 trials", [
            ("Table II tuned 0.891 / 4.928 / 5.051 (ours)", p),
            ("Table I initial 0.85 / 5 / 5", replace(p, c_lr=PAPER_INITIAL_C_LR, c_avg=PAPER_INITIAL_C_AVG,
                                                      c_std=PAPER_INITIAL_C_STD)),
            ("text initial 0.90 / 5 / 5", replace(p, c_lr=PAPER_INITIAL_C_LR_TEXT, c_avg=PAPER_INITIAL_C_AVG,
                                                   c_std=PAPER_INITIAL_C_STD)),
        ]),
        ("scheduled baseline: N_s reset", [("reset at each ε change (ours)", s),
                                           ("never reset (α = 1/N_s over the whole run)",
                                            replace(s, reset_visits_each_phase=False))]),
        ("scheduled baseline: γ", [("0.99 as Table I (ours)", s)]),
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    m = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    seeds = [trial_seed(args.seed, i) for i in range(args.trials)]
    print("| Decision | Reading | Reward mean ± std | At optimum | Mean steps |")
    print("|---|---|---|---|---|")
    t0 = time.perf_counter()
    for name, options in decisions():
        for label, p in options:
            mdp = PatrolMDP.from_map(m, RewardParams(invalid_move=p.invalid_move))
            opt = optimum(mdp).reward
            r, it, capped = run_trials(mdp, p, seeds, workers=args.workers)
            ra = np.asarray(r)
            cap = f" ({capped} capped)" if capped else ""
            print(f"| {name} | {label} | {ra.mean():.2f} ± {ra.std(ddof=1):.2f} | "
                  f"{np.mean(ra >= opt - 1e-9):.0%} | {np.mean(it):,.0f}{cap} |", flush=True)
    print(f"\n{args.trials} trials per row, seed {args.seed}, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
