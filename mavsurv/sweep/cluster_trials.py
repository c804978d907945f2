"""Fan the trials of one Nelder-Mead evaluation out over a Dask cluster.

:func:`mavsurv.planning.tune.tune` takes a ``trials`` callable with the signature of
:func:`mavsurv.planning.trials.run_trials` (``trials(mdp, params, seeds) ->
(rewards, iterations, capped)``); :class:`ClusterTrials` is one that splits the
seeds into one chunk per worker, runs each chunk with ``run_trials`` on a worker
(the worker builds the map's MDP once and keeps it) and returns the results in seed
order, so the objective is the same number as on a thread pool.  planning stays
free of Dask: the callable is passed in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from mavsurv.planning.learners.params import LearnerParams
from mavsurv.sweep.jobs import MapSource


def _trial_chunk(source: MapSource, params: LearnerParams, seeds: list[int]) -> tuple[list[float], list[int], int]:
    from mavsurv.planning.trials import run_trials
    from mavsurv.sweep.objectives import route_model
    from mavsurv.sweep.runner import cached_map

    smap = cached_map(source.sha256, source.text, source.path)
    mdp, _ = route_model(smap, source.sha256, params.invalid_move)
    return run_trials(mdp, params, seeds, workers=1)


class ClusterTrials:
    """A ``trials`` callable for :func:`~mavsurv.planning.tune.tune` that runs on a Dask client.

    Args:
        client: a connected ``distributed.Client``.
        source: the map being tuned (its text travels to the workers).
        chunks: chunks per evaluation; default one per worker.
    """

    def __init__(self, client: Any, source: MapSource, *, chunks: int | None = None) -> None:
        self.client = client
        self.source = source
        self.chunks = chunks
        self.evaluations = 0

    def __call__(self, mdp: Any, params: LearnerParams, seeds: Sequence[int]) -> tuple[list[float], list[int], int]:
        """Run one trial per seed on the cluster; results in seed order (``mdp`` is rebuilt on the workers)."""
        n = self.chunks or max(1, len(self.client.scheduler_info()["workers"]))
        size = max(1, math.ceil(len(seeds) / n))
        parts = [list(seeds[i:i + size]) for i in range(0, len(seeds), size)]
        futs = [self.client.submit(_trial_chunk, self.source, params, p, pure=False) for p in parts]
        rewards: list[float] = []
        iters: list[int] = []
        capped = 0
        for r, it, c in self.client.gather(futs):
            rewards += r
            iters += it
            capped += c
        self.evaluations += 1
        return rewards, iters, capped
