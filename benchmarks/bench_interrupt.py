"""Ctrl-C latency of ``mavsurv reproduce``: signal to process exit, against the old pool shutdown.

Run from the repository root::

    python3 benchmarks/bench_interrupt.py [--trials 2000] [--repeats 3]

Prints, for a ``reproduce --trials N`` run interrupted 1 s into its trials:

* ``cli``: wall time from SIGINT to the exit of ``python -m mavsurv reproduce``
  (cancelled queue, then ``os._exit``);
* ``peer``: in this process, the same trials under ``with ThreadPoolExecutor``
  (what ``run_trials`` did before): time from the interrupt until the ``with``
  block lets go, i.e. until every queued trial has run.

Both are medians of ``--repeats`` runs, measured in the same run of this script.
"""

from __future__ import annotations

import _thread
import argparse
import statistics
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAP = ROOT / "missions" / "paper-6x6.yaml"


def cli_latency(trials: int) -> float:
    proc = subprocess.Popen([sys.executable, "-m", "mavsurv", "reproduce", "--grid", str(MAP), "--trials",
                             str(trials)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    while "reproducing" not in proc.stderr.readline():
        pass
    time.sleep(1.0)
    t0 = time.perf_counter()
    proc.send_signal(2)
    proc.wait()
    return time.perf_counter() - t0


def peer_latency(trials: int) -> float:
    from mavsurv.planning.learners.run import learn
    from mavsurv.planning.mdp import PatrolMDP, RewardParams
    from mavsurv.planning.planner import default_params
    from mavsurv.planning.trials import trial_seed, worker_count
    from mavsurv.survey.survey_map import SurveyMap

    params = replace(default_params("paper"), record_history=False)
    mdp = PatrolMDP.from_map(SurveyMap.from_yaml(MAP), RewardParams(invalid_move=params.invalid_move))
    seeds = [trial_seed(0, i) for i in range(trials)]
    learn(mdp, params, seeds[0])  # compile / load the kernel first
    fired: list[float] = []

    def fire() -> None:
        time.sleep(1.0)
        fired.append(time.perf_counter())
        _thread.interrupt_main()

    threading.Thread(target=fire, daemon=True).start()
    try:
        with ThreadPoolExecutor(max_workers=worker_count(None)) as pool:
            futs = [pool.submit(learn, mdp, params, s) for s in seeds]
            for _ in as_completed(futs):
                pass
    except KeyboardInterrupt:
        pass
    return time.perf_counter() - fired[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=2000)
    ap.add_argument("--peer-trials", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    cli = statistics.median(cli_latency(a.trials) for _ in range(a.repeats))
    peer = statistics.median(peer_latency(a.peer_trials) for _ in range(a.repeats))
    print(f"cli  reproduce --trials {a.trials}: {cli:.2f} s from SIGINT to exit (median of {a.repeats})")
    print(f"peer with ThreadPoolExecutor, {a.peer_trials} trials: {peer:.2f} s from the interrupt to release")
    print(f"ratio peer/cli: {peer / cli:.0f}x")


if __name__ == "__main__":
    main()
