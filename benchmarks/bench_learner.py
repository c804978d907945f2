"""Learner kernel speed: numba kernel vs a pure-Python loop of the same algorithm.

Both run the paper's method (TD(0), α = C_lr^N_s, ε phases, ΔV criteria) on
the paper map with the same seed and the same step budget, and must produce
bit-identical value tables; the ratio is measured in the same run, so machine
noise affects both.  Also times a full paper trial, the scheduled baseline,
the improved planner and the first (cache-loading) call.

    python benchmarks/bench_learner.py [--steps 300000] [--repeats 15]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300_000, help="step budget of the like-for-like run")
    ap.add_argument("--repeats", type=int, default=15, help="kernel repeats (median taken)")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    import numpy as np

    from mavsurv.planning.learners import improved_params, learn, paper_params, scheduled_params
    from mavsurv.planning.learners.python_ref import learn_python
    from mavsurv.planning.learners.rng import seed_state
    from mavsurv.planning.mdp import PatrolMDP
    from mavsurv.survey.survey_map import SurveyMap

    m = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    mdp = PatrolMDP.from_map(m)
    t_import = time.perf_counter() - t0
    capped = paper_params(record_history=False, max_steps=args.steps)
    t0 = time.perf_counter()
    learn(mdp, capped, 0)
    t_first = time.perf_counter() - t0

    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        out = learn(mdp, capped, 1)
        times.append(time.perf_counter() - t0)
    k_rate = out.steps / statistics.median(times)
    t0 = time.perf_counter()
    ref_values, ref_steps = learn_python(mdp, capped, seed_state(1))
    p_rate = ref_steps / (time.perf_counter() - t0)
    same = ref_steps == out.steps and np.array_equal(np.asarray(ref_values), out.values)

    def full(params, seeds):
        n = 0
        t0 = time.perf_counter()
        for s in seeds:
            n += learn(mdp, params, s).steps
        return n / (time.perf_counter() - t0), n / len(seeds)

    paper_rate, paper_steps = full(paper_params(record_history=False), range(10))
    sched_rate, _ = full(scheduled_params(record_history=False), range(10))
    imp_rate, imp_steps = full(improved_params(record_history=False), range(50))

    print(f"machine: {platform.machine()}, {platform.python_version()}, {platform.processor() or 'cpu'}")
    print(f"import + map: {t_import:.2f} s; first kernel call (numba cache load or compile): {t_first:.2f} s")
    print(f"like-for-like, paper method, {out.steps:,} steps, one core:")
    print(f"  numba kernel : {k_rate / 1e6:8.2f} M steps/s (median of {args.repeats})")
    print(f"  pure Python  : {p_rate / 1e6:8.3f} M steps/s")
    print(f"  ratio        : {k_rate / p_rate:8.0f} x   (value tables bit-identical: {same})")
    print(f"full paper trial   : {paper_rate / 1e6:6.2f} M steps/s, {paper_steps:,.0f} steps/trial")
    print(f"scheduled baseline : {sched_rate / 1e6:6.2f} M steps/s (320,000 steps/trial)")
    print(f"improved planner   : {imp_rate / 1e6:6.2f} M steps/s incl. per-trial setup, {imp_steps:,.0f} steps/trial")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
