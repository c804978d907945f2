"""Held–Karp dynamic programming: the exact shortest tour over the targets (the ``tour`` baseline).

``best[S, j]`` is the cheapest path that leaves target 0, visits exactly the set
``S`` of the other targets and ends at ``j ∈ S``; ``best[S, j] = min_i best[S − j, i]
+ cost[i, j]``.  The table has ``2^(K−1) · (K−1)`` entries (15·2^15 ≈ 0.5 M for 16
targets, 4 MB); it is filled one subset size at a time with numpy, so a layer is a
handful of vector operations.  The tour is read back from the arg-min table.

Limit: :data:`MAX_TARGETS` (the tables grow by 2^K); the planner uses OR-Tools above 16.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

MAX_TARGETS = 20
"""Largest instance accepted (2^19 · 19 float64 = 80 MB of table)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class HeldKarpResult:
    """The optimal tour.

    Args:
        order: target indices, starting with 0 (cyclic: the last returns to 0).
        length: its cost (the optimum).
        states: table entries filled (``2^(K-1) · (K-1)``).
    """

    order: tuple[int, ...]
    length: float
    states: int


def held_karp(cost: npt.NDArray[np.float64]) -> HeldKarpResult:
    """The exact minimum-cost cyclic tour of the ``K × K`` matrix ``cost``.

    >>> c = np.array([[0, 1, 9, 1], [1, 0, 1, 9], [9, 1, 0, 1], [1, 9, 1, 0]], dtype=float)
    >>> r = held_karp(c)
    >>> r.order, r.length
    ((0, 1, 2, 3), 4.0)
    """
    k = cost.shape[0]
    if cost.shape != (k, k) or k < 2:
        raise ValueError(f"cost matrix of shape {cost.shape} not understood.")
    if k > MAX_TARGETS:
        raise ValueError(f"{k} targets: Held–Karp is limited to {MAX_TARGETS}.")
    n = k - 1
    if n == 1:
        return HeldKarpResult(order=(0, 1), length=float(cost[0, 1] + cost[1, 0]), states=1)
    full = 1 << n
    inner = np.asarray(cost[1:, 1:], dtype=np.float64)
    best = np.full((full, n), np.inf)
    parent = np.full((full, n), -1, dtype=np.int8)
    for j in range(n):
        best[1 << j, j] = cost[0, j + 1]
    masks = np.arange(full, dtype=np.int64)
    pop = np.zeros(full, dtype=np.int64)
    for b in range(n):
        pop += (masks >> b) & 1
    for size in range(2, n + 1):
        layer = masks[pop == size]
        for j in range(n):
            sel = layer[(layer >> j) & 1 == 1]
            prev = sel ^ (1 << j)
            cand = best[prev] + inner[:, j]  # (len(sel), n): via each last target i
            arg = np.argmin(cand, axis=1)
            best[sel, j] = cand[np.arange(len(sel)), arg]
            parent[sel, j] = arg
    closing = best[full - 1] + cost[1:, 0]
    j = int(np.argmin(closing))
    length = float(closing[j])
    order: list[int] = []
    mask = full - 1
    while j >= 0:
        order.append(j + 1)
        pj = int(parent[mask, j])
        mask ^= 1 << j
        j = pj if mask else -1
    return HeldKarpResult(order=(0, *reversed(order)), length=length, states=full * n)
