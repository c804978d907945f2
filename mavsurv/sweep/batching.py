"""Group jobs into batches big enough that scheduling costs little, small enough to balance.

A Dask task costs a few milliseconds of scheduler and transfer time (about 4.5 ms of
worker time per empty task measured on an idle 2-worker LocalCluster,
``docs/performance.md``), while a 6x6 trial of the improved planner takes about 1 ms.  So jobs travel in batches of
one group (same map, objective and method, hence similar cost), sized from the
group's measured job time to take about ``target_s`` (0.5 s by default: under
1 % overhead, and a kill or Ctrl-C loses at most that much per worker).  A
group's first batch is a single job that measures it; until it returns, other
groups go first.  Near the end batches
shrink so every worker keeps work (at most ``remaining / (2 x workers)`` jobs,
but never below a tenth of ``target_s`` of compute).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

from mavsurv.sweep.jobs import Job


class Batcher:
    """Hands out batches of jobs in grid order, sized by the measured cost of their group.

    Args:
        jobs: the jobs to run.
        n_workers: workers sharing them.
        target_s: wanted compute time of one batch.
        max_jobs: largest batch.
    """

    def __init__(self, jobs: Sequence[Job], n_workers: int, *, target_s: float = 0.5, max_jobs: int = 2000) -> None:
        if n_workers < 1 or target_s <= 0 or max_jobs < 1:
            raise ValueError(f"n_workers={n_workers}, target_s={target_s}, max_jobs={max_jobs} not understood.")
        self.n_workers = n_workers
        self.target_s = target_s
        self.max_jobs = max_jobs
        self._queues: dict[tuple[str, str, str], deque[Job]] = {}
        for j in jobs:
            self._queues.setdefault(j.group, deque()).append(j)
        self._remaining = len(jobs)
        self._cost: dict[tuple[str, str, str], tuple[float, int]] = {}  # group -> (seconds, jobs)
        self._probing: set[tuple[str, str, str]] = set()
        self.sizes: list[int] = []

    @property
    def remaining(self) -> int:
        """Jobs not handed out yet."""
        return self._remaining

    def job_seconds(self, group: tuple[str, str, str]) -> float | None:
        """Mean measured seconds per job of ``group``, None before any measurement."""
        s, n = self._cost.get(group, (0.0, 0))
        return s / n if n else None

    def next_batch(self) -> list[Job]:
        """The next batch (empty when all jobs are handed out)."""
        for g in [g for g, q in self._queues.items() if not q]:
            del self._queues[g]
        if not self._queues:
            return []
        # the first group whose cost is known or not yet probed; a group whose probe is still
        # running waits, unless every group does
        group = next((g for g in self._queues if g not in self._probing or g in self._cost),
                     next(iter(self._queues)))
        queue = self._queues[group]
        self._probing.add(group)
        est = self.job_seconds(group)
        if est is None:
            size = 1
        else:
            per_job = max(est, 1e-6)
            size = max(1, min(self.max_jobs, math.floor(self.target_s / per_job)))
            # the tail: share what is left, but never below a tenth of the target's compute
            tail = max(math.ceil(self._remaining / (2 * self.n_workers)), math.ceil(0.1 * self.target_s / per_job))
            size = min(size, tail)
        size = min(size, len(queue))
        batch = [queue.popleft() for _ in range(size)]
        self._remaining -= size
        self.sizes.append(size)
        return batch

    def observe(self, rows: Sequence[dict[str, Any]]) -> None:
        """Learn job costs from finished rows (their ``wall_s``)."""
        for r in rows:
            group = (r["map_sha256"], r["objective"], r["method"])
            s, n = self._cost.get(group, (0.0, 0))
            self._cost[group] = (s + float(r["wall_s"]), n + 1)
