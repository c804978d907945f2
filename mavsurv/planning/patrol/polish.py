"""Local search that polishes a learned tour: 2-opt and Or-opt moves until none helps.

* **2-opt** reverses the stretch between two legs when re-joining them is
  shorter; all ``K²`` pairs are priced at once with numpy.
* **Or-opt** moves a run of 1–3 consecutive targets (either way round) to the
  cheapest other place in the tour.

Both assume symmetric costs up to a constant per leg (true here: leg costs are
shortest-path lengths, plus the hold at the destination, the same for every leg).
The planner measures what this step adds to the learner (``docs/patrol.md``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

_EPS = 1e-9


def two_opt(order: Sequence[int], cost: npt.NDArray[np.float64]) -> list[int]:
    """Best-improvement 2-opt until no reversal shortens the cyclic tour."""
    t = np.asarray(order, dtype=np.int64)
    k = len(t)
    if k < 4:
        return [int(x) for x in t]
    ii, jj = np.triu_indices(k, 2)
    keep = ~((ii == 0) & (jj == k - 1))
    ii, jj = ii[keep], jj[keep]
    for _ in range(10 * k * k):
        nxt = np.roll(t, -1)
        delta = cost[t[ii], t[jj]] + cost[nxt[ii], nxt[jj]] - cost[t[ii], nxt[ii]] - cost[t[jj], nxt[jj]]
        b = int(np.argmin(delta))
        if delta[b] >= -_EPS:
            break
        i, j = int(ii[b]), int(jj[b])
        t[i + 1:j + 1] = t[i + 1:j + 1][::-1].copy()
    return [int(x) for x in t]


def or_opt(order: Sequence[int], cost: npt.NDArray[np.float64]) -> list[int]:
    """First-improvement Or-opt (runs of 1–3 targets, both orientations) until none helps."""
    t = [int(x) for x in order]
    k = len(t)
    if k < 5:
        return t
    improved = True
    while improved:
        improved = False
        for run in (1, 2, 3):
            for s in range(k):  # after a move the scan goes on from the next position
                seg = [t[(s + q) % k] for q in range(run)]
                rest = [t[(s + run + q) % k] for q in range(k - run)]  # starts after the run
                a, e = seg[0], seg[-1]
                p, n = rest[-1], rest[0]
                gain = cost[p, a] + cost[e, n] - cost[p, n]
                r = np.asarray(rest)
                nr = np.roll(r, -1)
                fwd = cost[r, a] + cost[e, nr] - cost[r, nr]
                rev = cost[r, e] + cost[a, nr] - cost[r, nr]
                fwd[-1] = rev[-1] = np.inf  # between p and n: where it was
                pos_f, pos_r = int(np.argmin(fwd)), int(np.argmin(rev))
                best, flip, pos = (fwd[pos_f], False, pos_f) if fwd[pos_f] <= rev[pos_r] else (rev[pos_r], True, pos_r)
                if best < gain - _EPS:
                    ins = seg[::-1] if flip else seg
                    t = rest[:pos + 1] + ins + rest[pos + 1:]
                    improved = True
    return t


def polish(order: Sequence[int], cost: npt.NDArray[np.float64]) -> list[int]:
    """2-opt and Or-opt alternately until neither improves; rotated back to start at ``order[0]``."""
    return counted_polish(order, cost)[0]


def counted_polish(order: Sequence[int], cost: npt.NDArray[np.float64]) -> tuple[list[int], int]:
    """:func:`polish`, and how many 2-opt + Or-opt rounds it took (a re-plan's work, ``docs/replan.md``)."""
    first = int(order[0])
    t = list(order)
    before = _length(t, cost)
    rounds = 0
    while True:
        rounds += 1
        t = or_opt(two_opt(t, cost), cost)
        after = _length(t, cost)
        if after >= before - _EPS:
            break
        before = after
    k = t.index(first)
    return t[k:] + t[:k], rounds


def _length(t: Sequence[int], cost: npt.NDArray[np.float64]) -> float:
    return float(sum(cost[t[i], t[(i + 1) % len(t)]] for i in range(len(t))))
