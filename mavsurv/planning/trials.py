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
from mavsurv.planning.learners.run import learn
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


def run_trials(
    mdp: PatrolMDP, params: LearnerParams, seeds: Sequence[int], *, workers: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> tuple[list[float], list[int], int]:
    """Run one trial per seed; returns (rewards, iterations, number capped), in seed order."""
    p = replace(params, record_history=False)
    n_workers = worker_count(workers)
    rewards = [math.nan] * len(seeds)
    iters = [0] * len(seeds)
    capped = 0
    if n_workers == 1:
        for i, sd in enumerate(seeds):
            out = learn(mdp, p, sd)
            rewards[i], iters[i], capped = out.reward, out.steps, capped + out.capped
            if progress is not None:
                progress(1)
        return rewards, iters, capped
    pool = ThreadPoolExecutor(max_workers=n_workers)
    try:
        futs = {pool.submit(learn, mdp, p, sd): i for i, sd in enumerate(seeds)}
        for fut in as_completed(futs):
            out = fut.result()
            i = futs[fut]
            rewards[i], iters[i], capped = out.reward, out.steps, capped + out.capped
            if progress is not None:
                progress(1)
    except BaseException:  # Ctrl-C, or a failed trial: drop the queue, do not wait for it
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return rewards, iters, capped


def worker_count(workers: int | None) -> int:
    """Threads to use: every core the process may run on when ``workers`` is None."""
    if workers is None:
        return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))
    if workers < 1:
        raise ValueError(f"workers={workers} not understood.")
    return workers
