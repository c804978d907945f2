"""Ablation: the effect of each change from the paper's method to the improved planner.

Runs every variant on the bundled maps and on random 6x6 maps with 3 targets
and random no-fly cells (never used to design the method), and prints a
Markdown table: mean greedy reward as % of the exact optimum, the worst
per-map mean, the largest std over seeds, and mean iterations.

    python benchmarks/ablation.py                    # full table (docs/ablation.md)
    python benchmarks/ablation.py --trials 5 --random-maps 5   # quick look
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from mavsurv.planning.learners.params import LearnerParams, improved_params, paper_params
from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
from mavsurv.planning.trials import run_trials, trial_seed
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ("paper-6x6", "nofly-6x6", "harbour-8x8", "campus-10x10")
CAP = 3_000_000  # step cap per trial, so variants that never meet their criterion end


def variants() -> list[tuple[str, LearnerParams]]:
    """(label, params): cumulative changes from the paper, then leave-one-out from improved."""
    paper = paper_params(max_steps=CAP)
    b = replace(paper, backup="max", alpha="one")
    c = replace(b, init="bound")
    d = replace(c, phase_criterion="residual")
    e = replace(d, n_random=0, phases=(1.0,))
    imp = improved_params(init="bound", max_steps=CAP)  # F: the learning kernel's greedy trials
    return [
        ("A paper, literal (TD(0), α=C_lr^N, ε phases, ΔV criteria)", paper),
        ("B = A + Bellman-optimality backup over the afterstate model (α=1)", b),
        ("C = B + admissible optimistic initial values", c),
        ("D = C + phase ends on a residual-free greedy trial", d),
        ("E = D − random steps and ε phases (greedy trials only), γ=0.99", e),
        ("F = E + γ=1 (finite horizon) (the default until 2026-12-18)", imp),
        ("G = F with the relaxation bound (RTDP, lazy values) = **improved** (default)", improved_params(max_steps=CAP)),
        ("F − optimistic init (V=0)", replace(imp, init="zero")),
        ("F with the loose constant bound", replace(imp, init="constant")),
        ("F with TD(0) sample backup, α=C_lr^N (paper rule)", replace(imp, backup="td", alpha="power")),
        ("F with ΔV criteria (4)/(5) instead of the residual stop", replace(imp, phase_criterion="dv")),
        ("F with ties to the first action", replace(imp, tie_break="first")),
    ]


def evaluate(maps: list[SurveyMap], params: LearnerParams, trials: int, seed: int, workers: int | None):
    """Per map: (mean %, std of reward, mean iterations, capped)."""
    out = []
    for m in maps:
        mdp = PatrolMDP.from_map(m, RewardParams(invalid_move=params.invalid_move))
        opt = optimum(mdp).reward
        seeds = [trial_seed(seed, i) for i in range(trials)]
        r, it, capped = run_trials(mdp, params, seeds, workers=workers)
        ra = np.asarray(r)
        out.append((100.0 * ra.mean() / opt, float(ra.std(ddof=1)) if trials > 1 else 0.0,
                    float(np.mean(it)), capped))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20, help="seeds per map (default 20)")
    ap.add_argument("--random-maps", type=int, default=24, help="random 6x6 maps (default 24)")
    ap.add_argument("--random-trials", type=int, default=10, help="seeds per random map (default 10)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--only", type=str, default=None, help="comma-separated variant letters, e.g. A,F")
    args = ap.parse_args(argv)
    bundled = [SurveyMap.from_yaml(ROOT / "missions" / f"{n}.yaml") for n in BUNDLED]
    # random maps are drawn from seeds 1000+ so they differ from any used while designing
    randoms = [random_map(1000 + i) for i in range(args.random_maps)]
    head = ["Variant"] + [f"{n}: % opt (std) iters" for n in BUNDLED]
    head += [f"{args.random_maps} random 6x6: mean % / worst map % / max std / maps ≥99 % & std ≤1"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    t0 = time.perf_counter()
    for label, p in variants():
        if args.only and label.split()[0] not in args.only.split(","):
            continue
        cells = [label]
        for pct, sd, it, capped in evaluate(bundled, p, args.trials, args.seed, args.workers):
            cells.append(f"{pct:.1f} ({sd:.2f}) {it:,.0f}" + (f" [{capped} capped]" if capped else ""))
        rnd = evaluate(randoms, p, args.random_trials, args.seed, args.workers)
        pcts = [x[0] for x in rnd]
        sds = [x[1] for x in rnd]
        ok = sum(1 for pc, sd, _, _ in rnd if pc >= 99.0 and sd <= 1.0)
        caps = sum(x[3] for x in rnd)
        cells.append(f"{np.mean(pcts):.1f} / {min(pcts):.1f} / {max(sds):.2f} / {ok}/{len(rnd)}"
                     + (f" [{caps} capped]" if caps else ""))
        print("| " + " | ".join(cells) + " |", flush=True)
    print(f"\n{args.trials} seeds per bundled map, {args.random_trials} per random map; "
          f"step cap {CAP:,}; {time.perf_counter() - t0:.0f} s.", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
