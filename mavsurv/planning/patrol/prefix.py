"""Partial visit sequences (prefixes) of a patrol and an admissible bound on how they can end.

The ``patrol`` planners grow a cyclic visit sequence from target ``s_0`` one
option ("fly the fastest legal path to target ``j``") at a time, and may close it
once every target has been passed.  A :class:`Prefix` carries what the objective
needs: the time now, each target's first and last pass and its largest closed
revisit interval.

:meth:`Prefix.bound` is a lower bound on the largest weighted time lag of every
completion: closed intervals are final; a target's open interval lasts at least
until the drone can be back on it (directly, or through the closing leg to
``s_0`` and the time of its first pass); and the map-wide bound of
:func:`.bounds.patrol_bound` holds for every loop.  Both learner
(:mod:`.patrol_learner`) and exact search (:mod:`.exact_patrol`) use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PatrolModel:
    """Leg times, weights and the bounds shared by all prefixes of one map.

    Args:
        cost: leg times ``c_ij`` (s), hold at the destination included.
        weights: target weights.
        ret: quickest return to the same target after leaving it (s).
        floor: a lower bound valid for every loop (:func:`.bounds.patrol_bound`).
        max_passes: longest sequence considered (passes per loop).
    """

    cost: FloatArray
    weights: FloatArray
    ret: FloatArray
    floor: float
    max_passes: int

    @property
    def k(self) -> int:
        """Number of targets."""
        return int(self.cost.shape[0])

    def root(self) -> Prefix:
        """The prefix holding only the first pass, over target 0 at time 0."""
        k = self.k
        first = np.full(k, -1.0)
        last = np.full(k, -1.0)
        first[0] = last[0] = 0.0
        return Prefix(seq=(0,), t_s=0.0, first=first, last=last, gap=np.zeros(k), n_seen=1)

    def close_value(self, p: Prefix) -> float:
        """The objective of the sequence ``p`` closed back to ``s_0`` (inf if it cannot close)."""
        cur = p.seq[-1]
        if p.n_seen < self.k or cur == 0:
            return math.inf
        period = p.t_s + float(self.cost[cur, 0])
        wrap = period - p.last + p.first
        return float(np.max(self.weights * np.maximum(p.gap, wrap)))

    def child(self, p: Prefix, j: int) -> Prefix:
        """The prefix after the option "fly to target ``j``"."""
        cur = p.seq[-1]
        t = p.t_s + float(self.cost[cur, j])
        first, last, gap = p.first.copy(), p.last.copy(), p.gap.copy()
        seen = p.n_seen
        if last[j] < 0:
            first[j] = t
            seen += 1
        else:
            gap[j] = max(gap[j], t - last[j])
        last[j] = t
        return Prefix(seq=(*p.seq, j), t_s=t, first=first, last=last, gap=gap, n_seen=seen)

    def bound(self, p: Prefix) -> float:
        """Lower bound on the objective of every closed completion of ``p`` (inf: none fits)."""
        k = self.k
        left = self.max_passes - len(p.seq)
        if left < k - p.n_seen:
            return math.inf
        cur = p.seq[-1]
        seen = p.last >= 0
        to_i = self.cost[cur].copy()
        to_i[cur] = self.ret[cur]
        back = self.ret[0] if cur == 0 else float(self.cost[cur, 0])
        reach = np.minimum(to_i, back + p.first)
        open_gap = np.where(seen, p.t_s - p.last + reach, 0.0)
        lb = float(np.max(self.weights * np.maximum(p.gap, open_gap)))
        return max(lb, self.floor)


@dataclass(frozen=True, slots=True)
class Prefix:
    """A partial visit sequence and its pass times (see the module text)."""

    seq: tuple[int, ...]
    t_s: float
    first: FloatArray
    last: FloatArray
    gap: FloatArray
    n_seen: int
