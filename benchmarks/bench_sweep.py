"""The same 200-job sweep on one process, on a Dask LocalCluster of 2 and on reproduce's thread pool.

Jobs: the paper map x {paper, scheduled, improved, exact} x 50 seeds.  All three
engines run the same jobs with the same seeds and the script checks they give the
same rewards.  Reported: wall times, speed-ups against one process, Dask's
overhead per job (worker time not spent in jobs, per job), the batching, and the
round-trip cost of one empty Dask task (why jobs travel in batches).

    python benchmarks/bench_sweep.py [--seeds 50] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("paper", "scheduled", "improved", "exact")


def _noop(x: int) -> int:
    return x


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)

    from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
    from mavsurv.planning.planner import default_params
    from mavsurv.planning.trials import run_trials
    from mavsurv.survey.survey_map import SurveyMap
    from mavsurv.sweep.engine import run_sweep
    from mavsurv.sweep.jobs import MapSource, build_grid
    from mavsurv.sweep.runner import run_batch, warm_up

    src = MapSource.read(ROOT / "missions" / "paper-6x6.yaml")
    seeds = list(range(args.seeds))
    jobs = build_grid([src], ["route"], list(METHODS), seeds)
    n = len(jobs)
    warm_up()  # kernels loaded in this process before any engine is timed

    # 1. one process, the sweep's own runner, no Dask
    t0 = time.perf_counter()
    rows1 = run_batch(jobs, {src.sha256: src.text})
    t_one = time.perf_counter() - t0
    compute_one = sum(r["wall_s"] for r in rows1)

    # 2. Dask LocalCluster of --workers processes, through run_sweep
    import resource

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        cpu0 = resource.getrusage(resource.RUSAGE_SELF)
        rep = run_sweep(jobs, {src.sha256: src.text}, Path(tmp), workers=args.workers)
        cpu1 = resource.getrusage(resource.RUSAGE_SELF)
        t_dask_total = time.perf_counter() - t0
        client_cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        import pandas as pd

        df = pd.read_parquet(Path(tmp) / "results.parquet")
    t_dask = rep.wall_s
    overhead_ms = (t_dask * rep.workers - rep.compute_s) / n * 1e3

    # 3. reproduce's thread pool (run_trials), same seeds, method by method
    smap = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    t0 = time.perf_counter()
    pool_rewards: dict[str, list[float]] = {}
    for m in METHODS:
        if m == "exact":
            pool_rewards[m] = [optimum(PatrolMDP.from_map(smap)).reward] * len(seeds)
            continue
        p = default_params(m)
        mdp = PatrolMDP.from_map(smap, RewardParams(invalid_move=p.invalid_move))
        pool_rewards[m], _, _ = run_trials(mdp, p, seeds, workers=args.workers)
    t_pool = time.perf_counter() - t0

    # same results everywhere
    one = {(r["method"], r["seed"]): r["value"] for r in rows1}
    dask = {(m, int(s)): v for m, s, v in zip(df["method"], df["seed"], df["value"], strict=True)}
    pool = {(m, s): pool_rewards[m][i] for m in METHODS for i, s in enumerate(seeds)}
    assert one == dask == pool, "engines disagree"

    # round trip of one empty task on a fresh LocalCluster
    import logging

    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None,
                      silence_logs=logging.CRITICAL) as cluster, Client(cluster) as client:
        client.gather([client.submit(_noop, i, pure=False) for i in range(20)])
        t0 = time.perf_counter()
        client.gather([client.submit(_noop, i, pure=False) for i in range(400)])
        task_ms = (time.perf_counter() - t0) / 400 * 1e3 * args.workers

    load = os.getloadavg()[0]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, load average {load:.1f}")
    print(f"jobs: {n} (paper-6x6 x {', '.join(METHODS)} x {len(seeds)} seeds); "
          f"job compute {compute_one:.2f} s in one process, {rep.compute_s:.2f} s on the cluster")
    print(f"1 process:                 {t_one:6.2f} s")
    print(f"LocalCluster of {rep.workers}:         {t_dask:6.2f} s  (speed-up {t_one / t_dask:.2f}x; "
          f"{t_dask_total:.2f} s with cluster start-up and warm-up: {t_one / t_dask_total:.2f}x)")
    print(f"reproduce thread pool of {args.workers}: {t_pool:6.2f} s  (speed-up {t_one / t_pool:.2f}x)")
    print(f"Dask overhead per job: {overhead_ms:.2f} ms of worker time ({rep.overhead_share * 100:.1f} % "
          f"of worker time); {rep.batches} batches, mean {n / rep.batches:.1f} jobs")
    print(f"client + scheduler process CPU during the cluster run: {client_cpu:.2f} s")
    print(f"one empty Dask task: {task_ms:.2f} ms of worker time")
    print("results: identical on all three engines")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
