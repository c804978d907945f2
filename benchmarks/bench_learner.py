"""Learner kernel speed: numba kernel vs a pure-Python loop of the same algorithm.

Both run one whole trial of the paper's method (TD(0), α = C_lr^N_s, every ε
phase from 0 to 1, ΔV criteria) on the paper map with the same seed, and must
produce bit-identical value tables and step counts; each is timed as the
median of several samples, interleaved in the same process, so the ratio is a
median over a median and machine noise affects both alike.  Also times full paper trials over
other seeds, the scheduled baseline, the improved planner and the first
(cache-loading) call.

    python benchmarks/bench_learner.py [--repeats 5] [--kernel-batch 20] [--py-repeats 3] [--steps N]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=None,
                    help="cap the like-for-like run (default: none, a whole trial through every ε phase)")
    ap.add_argument("--repeats", type=int, default=5, help="kernel samples of the like-for-like trial (median)")
    ap.add_argument("--kernel-batch", type=int, default=20, help="kernel runs timed together as one sample")
    ap.add_argument("--py-repeats", type=int, default=3, help="pure-Python runs of it (median)")
    args = ap.parse_args(argv)

    load0 = os.getloadavg()[0]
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
    like = paper_params(record_history=False)
    if args.steps is not None:
        like = paper_params(record_history=False, max_steps=args.steps)
    t0 = time.perf_counter()
    learn(mdp, like, 0)
    t_first = time.perf_counter() - t0

    # Interleaved, so both see the same machine: one kernel sample (a batch of runs, about as
    # long as a Python run would be at 1/100 the speed), then one Python run, and again.
    k_times: list[float] = []
    p_times: list[float] = []
    for r in range(max(args.repeats, args.py_repeats)):
        if r < args.repeats:
            t0 = time.perf_counter()
            for _ in range(args.kernel_batch):
                out = learn(mdp, like, 1)
            k_times.append((time.perf_counter() - t0) / args.kernel_batch)
        if r < args.py_repeats:
            t0 = time.perf_counter()
            ref_values, ref_steps = learn_python(mdp, like, seed_state(1))
            p_times.append(time.perf_counter() - t0)
    k_rate = out.steps / statistics.median(k_times)
    p_rate = ref_steps / statistics.median(p_times)
    same = ref_steps == out.steps and np.array_equal(np.asarray(ref_values), out.values)
    all_phases = out.phases_run == len(like.phases) and not out.capped

    def full(params, seeds):
        n = 0
        t0 = time.perf_counter()
        for s in seeds:
            n += learn(mdp, params, s).steps
        return n / (time.perf_counter() - t0), n / len(seeds)

    paper_rate, paper_steps = full(paper_params(record_history=False), range(2, 12))
    sched_rate, _ = full(scheduled_params(record_history=False), range(10))
    imp_rate, imp_steps = full(improved_params(record_history=False), range(50))

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"load average at start {load0:.1f} (other jobs share the cores when it is above ~0.5)")
    print(f"import + map: {t_import:.2f} s; first kernel call (numba cache load or compile): {t_first:.2f} s")
    print(f"like-for-like, paper method, seed 1, {out.steps:,} steps, {out.phases_run} of "
          f"{len(like.phases)} ε phases{'' if all_phases else ' (CAPPED: not every phase)'}, one core:")
    print(f"  numba kernel : {k_rate / 1e6:8.2f} M steps/s (median of {args.repeats} samples of "
          f"{args.kernel_batch} runs)")
    print(f"  pure Python  : {p_rate / 1e6:8.3f} M steps/s (median of {args.py_repeats} runs)")
    print(f"  ratio        : {k_rate / p_rate:8.0f} x   (median / median; value tables bit-identical: {same})")
    print(f"full paper trial   : {paper_rate / 1e6:6.2f} M steps/s, {paper_steps:,.0f} steps/trial")
    print(f"scheduled baseline : {sched_rate / 1e6:6.2f} M steps/s (320,000 steps/trial)")
    print(f"improved planner   : {imp_rate / 1e6:6.2f} M steps/s incl. per-trial setup, {imp_steps:,.0f} steps/trial")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
