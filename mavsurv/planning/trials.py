"""Seeded trials of a learner, run in parallel on a thread pool.

The numba kernel releases the GIL (``nogil=True``), so threads use every core
without process start-up or pickling, and the read-only MDP arrays are shared.
Trial ``i`` of a run seeded ``seed`` gets the same seed for every method
(common random numbers).  Tuning draws its seeds from a separate stream, so
tuning and evaluation never share a trial seed.

Interruption: a Ctrl-C (``KeyboardInterrupt`` in the waiting main thread)
cancels every trial not yet started and returns at once; the few trials running
on the workers finish on their own (one trial is tens of milliseconds, at most
``max_steps`` steps, about 0.6 s).  ``with ThreadPoolExecutor`` would instead wait
for every queued trial (11.7 s for 500).  Results are unchanged: trials are still
submitted all at once and stored by index.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import replace
from typing import Literal

import numpy as np

from mavsurv.planning.learners.params import LearnerParams
from mavsurv.planning.learners.run import LearnOutcome, learn
from mavsurv.planning.mdp import PatrolMDP

#: Seed streams: evaluation trials and Nelder-Mead tuning trials.
Stream = Literal["evaluate", "tune"]
_STREAM_KEY = {"evaluate": 0, "tune": 1}


def trial_seed(seed: int, trial: int, stream: Stream = "evaluate") -> int:
    """The 64-bit seed of trial ``trial`` of a run seeded ``seed`` (same for every method).

    ``stream="tune"`` gives the tuning trials' seeds; evaluation seeds keep the
    two-word entropy they always had, so published figures stay reproducible.
    """
    if seed < 0 or trial < 0:
        raise ValueError(f"seed={seed}, trial={trial} not understood (non-negative).")
    entropy = [int(seed), int(trial)] if stream == "evaluate" else [int(seed), int(trial), _STREAM_KEY[stream]]
    words = np.random.SeedSequence(entropy).generate_state(2, dtype=np.uint32)
    return int(words[0]) << 32 | int(words[1])


TrialSet = tuple[PatrolMDP, LearnerParams, Sequence[int]]


def run_trials(
    mdp: PatrolMDP, params: LearnerParams, seeds: Sequence[int], *, workers: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> tuple[list[float], list[int], int]:
    """Run one trial per seed; returns (rewards, iterations, number capped), in seed order."""
    return run_trial_sets([(mdp, params, seeds)], workers=workers, progress=progress)[0]


def run_trial_sets(
    sets: Sequence[TrialSet], *, workers: int | None = None, progress: Callable[[int], None] | None = None,
) -> list[tuple[list[float], list[int], int]]:
    """:func:`run_trials` of several (mdp, params, seeds) sets on one pool, each set's results in seed order.

    All trials are queued at once, so the workers stay busy from one set to the next
    (``reproduce`` runs its methods this way: a set's first trial, which loads its
    kernel, overlaps the other workers' trials).  Results do not depend on the order.
    """
    jobs = [(k, i, mdp, replace(params, record_history=False), sd)
            for k, (mdp, params, seeds) in enumerate(sets) for i, sd in enumerate(seeds)]
    results = [([math.nan] * len(seeds), [0] * len(seeds), [0]) for _, _, seeds in sets]

    def store(k: int, i: int, out: LearnOutcome) -> None:
        rewards, iters, capped = results[k]
        rewards[i], iters[i] = out.reward, out.steps
        capped[0] += out.capped
        if progress is not None:
            progress(1)

    if worker_count(workers) == 1:
        for k, i, mdp, p, sd in jobs:
            store(k, i, learn(mdp, p, sd))
    else:
        pool = ThreadPoolExecutor(max_workers=worker_count(workers))
        try:
            futs = {pool.submit(learn, mdp, p, sd): (k, i) for k, i, mdp, p, sd in jobs}
            for fut in as_completed(futs):
                store(*futs[fut], fut.result())
        except BaseException:  # Ctrl-C, or a failed trial: drop the queue, do not wait for it
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
    return [(rewards, iters, capped[0]) for rewards, iters, capped in results]


def worker_count(workers: int | None) -> int:
    """Threads to use: every core the process may run on when ``workers`` is None."""
    if workers is None:
        return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))
    if workers < 1:
        raise ValueError(f"workers={workers} not understood.")
    return workers
