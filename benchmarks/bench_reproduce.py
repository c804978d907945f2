"""`mavsurv reproduce` wall time against past revisions in the same run, and its thread scaling.

Default: each round runs ``mavsurv reproduce --grid missions/paper-6x6.yaml --trials N -q``
(paper, scheduled and improved, N trials each, all cores) in a fresh process for this
checkout and for every ``--baseline REV`` (extracted with ``git archive``), one
after the other, after one untimed warm-up run each (numba cache).  It prints the
median wall and CPU time per revision, the ratio to this checkout and the load
average before each round.  A shared machine slows every run; the ratio is the
figure to read.  The runs use ``--json``: the script also prints the part of the wall
time spent outside ``reproduce()`` (start-up: imports, map, numba cache loads; the
JSON's ``wall_s`` is the rest) and checks that every revision printed the same
numbers as this checkout (the JSON without ``wall_s``).

``--scaling``: ``reproduce()`` in this process with ``workers=1`` and ``workers=2``
(methods paper and scheduled), wall and CPU time, and that the results are identical.

``--profile``: where the time of ``reproduce`` goes, in this process (CPU seconds of
the main thread): importing it, the first trial of each method (numba's cache load),
the kernel call against the whole ``learn()`` of a trial (the Python around it), the
kernel's cost per step by ε (the scheduled baseline with every phase at one ε), and
the paper method's steps per ε phase.

    python benchmarks/bench_reproduce.py [--trials 500] [--rounds 3] [--baseline 185b22e] [--scaling]
    python benchmarks/bench_reproduce.py --profile [--trials 50]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import ROOT, env_for, short, tree


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _reproduce_cli(root: Path, trials: int) -> tuple[float, float, dict[str, object]]:
    cmd = [sys.executable, "-m", "mavsurv.cli", "reproduce", "--grid", str(ROOT / "missions" / "paper-6x6.yaml"),
           "--trials", str(trials), "-q", "--json"]
    c0, t0 = _child_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, env=env_for(root), capture_output=True, text=True, cwd=root, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"reproduce failed in {root}:\n{proc.stderr}")
    return time.perf_counter() - t0, _child_cpu() - c0, json.loads(proc.stdout)


def compare(trials: int, rounds: int, baselines: list[str]) -> bool:
    """The CLI against past revisions, interleaved rounds."""
    roots = {"this checkout": ROOT, **{short(r): tree(r) for r in baselines}}
    for root in roots.values():
        _reproduce_cli(root, 2)  # numba cache load or compile, not timed
    walls: dict[str, list[float]] = {k: [] for k in roots}
    cpus: dict[str, list[float]] = {k: [] for k in roots}
    starts: dict[str, list[float]] = {k: [] for k in roots}
    docs: dict[str, dict[str, object]] = {}
    loads = []
    for _ in range(rounds):
        loads.append(os.getloadavg()[0])
        for name, root in roots.items():
            w, c, doc = _reproduce_cli(root, trials)
            walls[name].append(w)
            cpus[name].append(c)
            starts[name].append(w - float(doc.pop("wall_s")))  # type: ignore[arg-type]
            docs[name] = doc
    print(f"mavsurv reproduce --grid missions/paper-6x6.yaml --trials {trials} -q (paper, scheduled, improved; "
          f"{os.cpu_count()} threads); {rounds} rounds, load average before each: "
          f"{', '.join(f'{x:.1f}' for x in loads)}; medians:")
    me_w, me_c = statistics.median(walls["this checkout"]), statistics.median(cpus["this checkout"])
    for name in roots:
        w, c = statistics.median(walls[name]), statistics.median(cpus[name])
        ratio = "" if name == "this checkout" else f"   {w / me_w:.2f}x this checkout's wall, {c / me_c:.2f}x its CPU"
        print(f"  {name:<14} {w:6.1f} s wall (range {min(walls[name]):.1f}-{max(walls[name]):.1f}), "
              f"{c:6.1f} s CPU, {statistics.median(starts[name]):.2f} s outside reproduce(){ratio}")
    same = all(doc == docs["this checkout"] for doc in docs.values())
    print(f"  every revision printed the same numbers (JSON without wall_s): {same}")
    return same


def scaling(trials: int) -> bool:
    """reproduce() on one and on two worker threads, same trials, same process."""
    from mavsurv.planning.reproduce import reproduce
    from mavsurv.survey.survey_map import SurveyMap

    m = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    reproduce(m, trials=2, methods=("paper",), workers=1)  # numba cache load, not timed
    rows = {}
    for workers in (1, 2):
        load = os.getloadavg()[0]
        c0, t0 = time.process_time(), time.perf_counter()
        res = reproduce(m, trials=trials, methods=("paper", "scheduled"), workers=workers)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rows[workers] = (wall, res)
        print(f"workers={workers}: {wall:6.1f} s wall, {cpu:6.1f} s CPU ({cpu / wall:4.0%} of one core), "
              f"load average before {load:.1f}")
    same = all(rows[1][1].methods[k].rewards == rows[2][1].methods[k].rewards for k in ("paper", "scheduled"))
    print(f"scaling 1 -> 2 threads: {rows[1][0] / rows[2][0]:.2f}x (results identical: {same})")
    return same


def profile(trials: int) -> None:
    """Where reproduce's time goes (see the module notes)."""
    c0 = time.thread_time()
    import mavsurv.planning.reproduce  # noqa: F401  (timed: what reproduce imports)

    print(f"import mavsurv.planning.reproduce: {time.thread_time() - c0:.2f} s CPU "
          f"(load average {os.getloadavg()[0]:.1f})")
    import numpy as np

    from mavsurv.planning.learners import learn
    from mavsurv.planning.learners.run import kernel_call
    from mavsurv.planning.mdp import PatrolMDP
    from mavsurv.planning.planner import default_params
    from mavsurv.survey.survey_map import SurveyMap

    mdp = PatrolMDP.from_map(SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml"))
    for m in ("paper", "scheduled", "improved"):
        c0 = time.thread_time()
        learn(mdp, default_params(m, record_history=False), 0)
        print(f"first {m} trial (numba cache load + the trial): {time.thread_time() - c0:.3f} s CPU")
    for m in ("paper", "scheduled"):
        p = default_params(m, record_history=False)
        k_cpu = steps = 0.0
        c0 = time.thread_time()
        for s in range(trials):
            call = kernel_call(mdp, p, s)
            c1 = time.thread_time()
            call.kernel(*call.args)
            k_cpu += time.thread_time() - c1
            steps += int(call.out[0])
        prep = time.thread_time() - c0 - k_cpu
        c0 = time.thread_time()
        for s in range(trials):
            learn(mdp, p, s)
        whole = (time.thread_time() - c0) / trials
        print(f"{m}: kernel {k_cpu / trials * 1e3:.2f} ms a trial ({steps / k_cpu / 1e6:.1f} M steps/s, "
              f"{steps / trials:,.0f} steps), preparing its arguments {prep / trials * 1e3:.3f} ms, "
              f"whole learn() {whole * 1e3:.2f} ms: the Python around the kernel is "
              f"{(whole - k_cpu / trials) / whole:.1%}")
    sched = default_params("scheduled", record_history=False)
    print("kernel cost per step by ε (scheduled baseline, every phase at that ε, 10 trials):")
    for g in (0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0):
        p = replace(sched, phases=(g,) * len(sched.phases))
        learn(mdp, p, 0)
        c0 = time.thread_time()
        n = sum(learn(mdp, p, s).steps for s in range(10))
        print(f"  P(greedy) = {g:.1f}: {(time.thread_time() - c0) / n * 1e9:5.1f} ns a step")
    lengths = []
    for s in range(10):
        out = learn(mdp, default_params("paper"), s)
        assert out.history is not None
        starts = [a for a, _ in out.history.phase_starts] + [out.steps]
        lengths.append(np.diff(starts))
    mean = np.mean(lengths, axis=0)
    print("paper method, mean steps per ε phase over seeds 0-9: " + ", ".join(
        f"{g:.1f}: {n:,.0f}" for g, n in zip(default_params("paper").phases, mean, strict=True)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=500, help="trials per method")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds of the CLI comparison")
    ap.add_argument("--baseline", action="append", default=[], metavar="REV", help="a past revision to time too")
    ap.add_argument("--scaling", action="store_true", help="time workers=1 vs 2 in this process instead")
    ap.add_argument("--profile", action="store_true", help="where reproduce's time goes, in this process")
    args = ap.parse_args(argv)
    if args.profile:
        profile(args.trials)
        return 0
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    if args.scaling:
        return 0 if scaling(args.trials) else 1
    return 0 if compare(args.trials, args.rounds, args.baseline) else 1


if __name__ == "__main__":
    raise SystemExit(main())
