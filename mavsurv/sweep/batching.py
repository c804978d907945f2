"""Group jobs into batches big enough that scheduling costs little, small enough to balance.

A Dask task costs a few milliseconds of scheduler and transfer time (about 4.5 ms of
worker time per empty task on an idle 2-worker LocalCluster, ``docs/performance.md``),
while a 6x6 trial of the improved planner takes about 1 ms.  So jobs travel in batches
of one group (same map, objective and method, hence similar cost), sized from the
group's measured job time to take about ``target_s`` of compute (0.5 s by default:
about 1 % overhead, and a kill or Ctrl-C loses at most that much per worker).

- A group's first batch is a single job that measures it.  That job also pays the
  worker's one-off costs for the group (parsing the map, building its model: 2.5-12
  times a later job on the paper map), so once a batch of several jobs has come back,
  only such batches set the estimate.
- Then the group with the most compute left goes first: long jobs early, cheap ones
  fill the tail.
- Near the end a batch takes at most ``compute left / (2 x workers)`` seconds, so the
  workers finish together, but never less than a tenth of ``target_s``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

from mavsurv.sweep.jobs import Job

_TAIL_SHARE = 2.0  # a tail batch takes at most 1 / (2 x workers) of the compute left


class Batcher:
    """Hands out batches of jobs of one group each, sized and ordered by the group's measured cost.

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
        self._cost: dict[tuple[str, str, str], tuple[float, int]] = {}  # group -> (seconds, jobs), all batches
        self._bulk: dict[tuple[str, str, str], tuple[float, int]] = {}  # the same, batches of 2+ jobs only
        self._probing: set[tuple[str, str, str]] = set()
        self.sizes: list[int] = []

    @property
    def remaining(self) -> int:
        """Jobs not handed out yet."""
        return self._remaining

    def job_seconds(self, group: tuple[str, str, str]) -> float | None:
        """Mean seconds per job of ``group``, from batches of several jobs once any came back; None before."""
        s, n = self._bulk.get(group) or self._cost.get(group, (0.0, 0))
        return s / n if n else None

    def next_batch(self) -> list[Job]:
        """The next batch (empty when all jobs are handed out)."""
        for g in [g for g, q in self._queues.items() if not q]:
            del self._queues[g]
        if not self._queues:
            return []
        unprobed = [g for g in self._queues if g not in self._probing]
        known = {g: est for g in self._queues if (est := self.job_seconds(g)) is not None}
        if unprobed:
            group = unprobed[0]  # probe every group first, in grid order
        elif known:
            # the most remaining compute first, so the cheap groups fill the tail
            group = max(known, key=lambda g: known[g] * len(self._queues[g]))
        else:
            group = next(iter(self._queues))  # every probe still running: one more single job
        queue = self._queues[group]
        self._probing.add(group)
        est = known.get(group)
        if est is None:
            size = 1
        else:
            per_job = max(est, 1e-6)
            # the tail: a batch takes at most a share of the compute left, so the workers finish
            # together, but never less than a tenth of the target
            mean_known = sum(known.values()) / len(known)
            left_s = sum(known.get(g, mean_known) * len(q) for g, q in self._queues.items())
            slot_s = min(self.target_s, max(left_s / (self.n_workers * _TAIL_SHARE), 0.1 * self.target_s))
            size = max(1, min(self.max_jobs, math.floor(slot_s / per_job)))
        size = min(size, len(queue))
        batch = [queue.popleft() for _ in range(size)]
        self._remaining -= size
        self.sizes.append(size)
        return batch

    def observe(self, rows: Sequence[dict[str, Any]]) -> None:
        """Learn job costs from the finished rows of one batch (their ``wall_s``)."""
        tables = (self._cost, self._bulk) if len(rows) > 1 else (self._cost,)
        for r in rows:
            group = (r["map_sha256"], r["objective"], r["method"])
            for table in tables:
                s, n = table.get(group, (0.0, 0))
                table[group] = (s + float(r["wall_s"]), n + 1)
