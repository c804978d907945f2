"""Learner kernel speed against peers measured in the same run, one thread, the paper map.

1. Peer: an independent plain numba TD(0) of the paper's method and of the
   scheduled baseline (``benchmarks/peer_td0.py``, written from the paper, not from
   the kernel).  Kernel and peer run the same seeds (``--seeds``) in alternating
   samples (``--samples``); a sample's rate is its steps over the CPU time of the
   thread that ran it (``time.thread_time``: on a shared machine wall time mostly
   measures the other jobs).  The ratio is kernel rate / peer rate, given as the
   median and the range over samples.
   Since the two draw different random numbers, their mean rewards and steps per
   trial are printed too: they must agree (same algorithm), not match bit for bit.
2. ``--baseline REV`` (repeatable): the kernel of a past revision, timed in its own
   process on the same seeds, its samples interleaved with the others.
3. Like-for-like against the pure-Python loop of the same algorithm
   (``mavsurv.planning.learners.python_ref``): one whole paper trial, bit-identical
   value tables and step counts required; ``--py-repeats 0`` skips it (minutes).
4. Full paper trials, the scheduled baseline, the improved planner, the first call.
5. Chunked against one call (``plan``'s progress bar): the same trials run in chunks of
   ``PROGRESS_CHUNK_STEPS`` steps with a progress callback (the resumable kernel) and in
   one call, alternating samples in the same run; their tables must be bit-identical.
   ``--only chunked`` runs this part alone.

    python benchmarks/bench_learner.py [--samples 7] [--seeds 10] [--baseline 185b22e] [--py-repeats 3]
    python benchmarks/bench_learner.py --only chunked [--samples 7] [--seeds 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

#: Runs in a baseline revision's process: times that revision's kernel on request.
_WORKER = r"""
import json, sys, time
import mavsurv
assert not mavsurv.__file__.startswith(sys.argv[2]), "the baseline imported this checkout"
from mavsurv.planning.learners import learn, paper_params, scheduled_params
from mavsurv.planning.mdp import PatrolMDP
from mavsurv.survey.survey_map import SurveyMap
mdp = PatrolMDP.from_map(SurveyMap.from_yaml(sys.argv[1]))
make = {"paper": paper_params, "scheduled": scheduled_params}
for m in make.values():
    learn(mdp, m(record_history=False), 0)  # numba cache load or compile, not timed
print("ready", flush=True)
for line in sys.stdin:
    method, seeds = line.split()
    p = make[method](record_history=False)
    t0 = time.thread_time()
    n = sum(learn(mdp, p, s).steps for s in range(int(seeds)))
    print(json.dumps([n, time.thread_time() - t0]), flush=True)
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=7, help="alternating samples per method and implementation")
    ap.add_argument("--seeds", type=int, default=10, help="trials (seeds 0..N-1) per sample")
    ap.add_argument("--baseline", action="append", default=[], metavar="REV",
                    help="also time this revision's kernel (git rev), in its own process")
    ap.add_argument("--steps", type=int, default=None,
                    help="cap the like-for-like run (default: none, a whole trial through every ε phase)")
    ap.add_argument("--repeats", type=int, default=5, help="kernel samples of the like-for-like trial (median)")
    ap.add_argument("--kernel-batch", type=int, default=20, help="kernel runs timed together as one sample")
    ap.add_argument("--py-repeats", type=int, default=3, help="pure-Python runs of it (median); 0 skips")
    ap.add_argument("--only", choices=["chunked"], default=None, help="run only part 5 (chunked vs one call)")
    args = ap.parse_args(argv)
    if args.only == "chunked":
        return chunked_vs_one_call(args.samples, args.seeds)

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    import numpy as np
    from peer_td0 import td0

    from mavsurv.planning.learners import improved_params, learn, paper_params, scheduled_params
    from mavsurv.planning.learners.python_ref import learn_python
    from mavsurv.planning.learners.rng import seed_state
    from mavsurv.planning.mdp import PatrolMDP
    from mavsurv.survey.survey_map import SurveyMap

    map_path = ROOT / "missions" / "paper-6x6.yaml"
    m = SurveyMap.from_yaml(map_path)
    mdp = PatrolMDP.from_map(m)
    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    learn(mdp, paper_params(record_history=False), 0)
    t_first = time.perf_counter() - t0
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"load average at start {load0:.1f} (other jobs share the cores when it is above ~0.5)")
    print(f"import + map: {t_import:.2f} s; first kernel call (numba cache load or compile): {t_first:.2f} s")

    # -- 1 + 2: kernel vs the independent peer vs past revisions ------------------------------
    methods = {"paper": paper_params(record_history=False), "scheduled": scheduled_params(record_history=False)}

    def peer(p, seed):
        probs = np.asarray(p.greedy_probs, dtype=np.float64)
        phase_steps = np.asarray(p.phase_steps or (0,) * probs.size, dtype=np.int64)
        steps, values = td0(mdp.next_state, mdp.reward, mdp.done, mdp.initial_state, seed, p.alpha == "power",
                            probs, phase_steps, p.n_random, p.c_lr, p.gamma, p.n_u, p.n_c_window, p.c_avg,
                            p.c_std, p.max_steps)
        return steps, mdp.rollout(values, p.gamma)[1]

    workers = {}
    for rev in args.baseline:
        from baseline import env_for, short, tree

        root = tree(rev)  # cwd too: ``python -c`` puts the working directory first on sys.path
        proc = subprocess.Popen([sys.executable, "-c", _WORKER, str(map_path), str(ROOT)], env=env_for(root), cwd=root,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        workers[short(rev)] = proc

    rates: dict[tuple[str, str], list[float]] = {}
    quality: dict[tuple[str, str], tuple[float, float]] = {}
    for name, p in methods.items():
        peer(p, 0)  # compile or cache load, not timed
        for _ in range(args.samples):
            t0 = time.thread_time()
            outs = [learn(mdp, p, s) for s in range(args.seeds)]
            rates.setdefault(("kernel", name), []).append(sum(o.steps for o in outs) / (time.thread_time() - t0))
            quality["kernel", name] = (float(np.mean([o.reward for o in outs])),
                                       float(np.mean([o.steps for o in outs])))
            t0 = time.thread_time()
            res = [peer(p, s) for s in range(args.seeds)]
            rates.setdefault(("peer", name), []).append(sum(r[0] for r in res) / (time.thread_time() - t0))
            quality["peer", name] = (float(np.mean([r[1] for r in res])), float(np.mean([r[0] for r in res])))
            for rev, proc in workers.items():
                assert proc.stdin is not None and proc.stdout is not None
                proc.stdin.write(f"{name} {args.seeds}\n")
                proc.stdin.flush()
                n, wall = json.loads(proc.stdout.readline())
                rates.setdefault((rev, name), []).append(n / wall)
    for proc in workers.values():
        assert proc.stdin is not None
        proc.stdin.close()
        proc.wait()
    load1 = os.getloadavg()[0]
    print(f"kernel vs peers, paper map, one thread, steps per CPU-second, {args.samples} alternating samples of seeds "
          f"0..{args.seeds - 1} per method (load average {load0:.1f} -> {load1:.1f}):")
    for name in methods:
        k = rates["kernel", name]
        print(f"  {name}:")
        print(f"    this kernel      : {statistics.median(k) / 1e6:6.2f} M steps/s (median; "
              f"mean reward {quality['kernel', name][0]:.2f}, {quality['kernel', name][1]:,.0f} steps/trial)")
        print(f"    peer (peer_td0)  : {statistics.median(rates['peer', name]) / 1e6:6.2f} M steps/s (median; "
              f"mean reward {quality['peer', name][0]:.2f}, {quality['peer', name][1]:,.0f} steps/trial)")
        for rev in workers:
            print(f"    kernel at {rev:<7}: {statistics.median(rates[rev, name]) / 1e6:6.2f} M steps/s (median)")
        for other in ("peer", *workers):
            ratios = [a / b for a, b in zip(k, rates[other, name], strict=True)]
            print(f"    this kernel / {other:<7}: {statistics.median(k) / statistics.median(rates[other, name]):.2f}x "
                  f"(median / median; per sample {min(ratios):.2f}-{max(ratios):.2f}x)")

    # -- 3: like-for-like against the pure-Python loop ------------------------------------------
    same = True
    if args.py_repeats > 0:
        like = paper_params(record_history=False)
        if args.steps is not None:
            like = paper_params(record_history=False, max_steps=args.steps)
        # Interleaved, so both see the same machine: one kernel sample (a batch of runs), then one
        # Python run, and again.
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
        print(f"like-for-like, paper method, seed 1, {out.steps:,} steps, {out.phases_run} of "
              f"{len(like.phases)} ε phases{'' if all_phases else ' (CAPPED: not every phase)'}, one core:")
        print(f"  numba kernel : {k_rate / 1e6:8.2f} M steps/s (median of {args.repeats} samples of "
              f"{args.kernel_batch} runs)")
        print(f"  pure Python  : {p_rate / 1e6:8.3f} M steps/s (median of {args.py_repeats} runs)")
        print(f"  ratio        : {k_rate / p_rate:8.0f} x   (median / median; value tables bit-identical: {same})")

    # -- 4: whole trials ---------------------------------------------------------------------------
    def full(params, seeds):
        n = 0
        t0 = time.perf_counter()
        for s in seeds:
            n += learn(mdp, params, s).steps
        return n / (time.perf_counter() - t0), n / len(seeds)

    paper_rate, paper_steps = full(paper_params(record_history=False), range(2, 12))
    sched_rate, _ = full(scheduled_params(record_history=False), range(10))
    imp_rate, imp_steps = full(improved_params(record_history=False), range(50))
    print(f"full paper trial   : {paper_rate / 1e6:6.2f} M steps/s, {paper_steps:,.0f} steps/trial")
    print(f"scheduled baseline : {sched_rate / 1e6:6.2f} M steps/s (320,000 steps/trial)")
    print(f"improved planner   : {imp_rate / 1e6:6.2f} M steps/s incl. per-trial setup, {imp_steps:,.0f} steps/trial")
    return max(0 if same else 1, chunked_vs_one_call(args.samples, args.seeds))


def chunked_vs_one_call(samples: int, seeds: int) -> int:
    """Part 5: steps per CPU-second of chunked trials (with progress) over one-call trials, same run."""
    import numpy as np

    from mavsurv.planning.learners import learn, paper_params, scheduled_params
    from mavsurv.planning.learners.run import PROGRESS_CHUNK_STEPS
    from mavsurv.planning.mdp import PatrolMDP
    from mavsurv.survey.survey_map import SurveyMap

    mdp = PatrolMDP.from_map(SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml"))
    load0 = os.getloadavg()[0]
    reports = [0]

    def count(done: int, total: int) -> None:
        reports[0] += 1

    ok = True
    lines = []
    for name, make in (("paper", paper_params), ("scheduled", scheduled_params)):
        p = make(record_history=False)
        learn(mdp, p, 0)  # numba cache load or compile of both specialisations, not timed
        learn(mdp, p, 0, progress=count)
        one: list[float] = []
        chunked: list[float] = []
        for _ in range(samples):
            t0 = time.thread_time()
            a = [learn(mdp, p, s) for s in range(seeds)]
            one.append(sum(o.steps for o in a) / (time.thread_time() - t0))
            reports[0] = 0
            t0 = time.thread_time()
            b = [learn(mdp, p, s, progress=count, chunk_steps=PROGRESS_CHUNK_STEPS) for s in range(seeds)]
            chunked.append(sum(o.steps for o in b) / (time.thread_time() - t0))
            ok = ok and all(np.array_equal(x.values, y.values) and x.steps == y.steps for x, y in zip(a, b, strict=True))
        ratios = [c / o for c, o in zip(chunked, one, strict=True)]
        lines.append(f"  {name}: one call {statistics.median(one) / 1e6:6.2f} M steps/s, chunked "
                     f"{statistics.median(chunked) / 1e6:6.2f} M steps/s ({reports[0] / seeds:.1f} calls/trial); "
                     f"chunked / one call {statistics.median(chunked) / statistics.median(one):.3f} "
                     f"(per sample {min(ratios):.3f}-{max(ratios):.3f})")
    print(f"chunked ({PROGRESS_CHUNK_STEPS:,} steps a call, progress callback) vs one call, paper map, one thread, "
          f"steps per CPU-second, {samples} alternating samples of seeds 0..{seeds - 1} "
          f"(load average {load0:.1f} -> {os.getloadavg()[0]:.1f}):")
    print("\n".join(lines))
    print(f"  value tables and steps bit-identical: {ok}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
