"""Held–Karp's Lagrangian 1-tree bound that keeps its node multipliers, so that a re-plan can start from them.

:func:`lagrangian_one_tree` is the subgradient behind :func:`.bounds.one_tree_bound`
(the same steps, the same 1-trees: with no start multipliers it returns the same
bound, checked by ``tests/planning/test_warm_start.py``) that also returns the
penalties ``π`` it reached and the steps it took.  The penalties are what the
bound *learned* about the site: a re-plan after a small change
(:mod:`.warm`) starts from the old ``π`` (``pi0``) and a smaller first step,
and needs far fewer minimum spanning trees for the same certificate.  Any ``π``
gives a valid bound, so starting anywhere never makes the bound wrong, only
looser or tighter; the certificate is still checked against the value it
certifies (:func:`.bounds.check_bound`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import minimum_spanning_tree

FloatArray = npt.NDArray[np.float64]
WARM_PATIENCE = 5
"""Steps without a better bound before the step is halved, from old multipliers (a cold start: 10).

Measured on 40-target maps (``benchmarks/bench_warm_start.py``): from the old ``π`` a smaller first
step was slower, not faster (the structure of the 1-tree changes with the map), while halving
twice as soon reached the cold bound in about 40 % fewer steps."""
WARM_SETTLE_RTOL = 1e-5
"""A re-plan's 1-tree stops once 15 steps raised it by less than this fraction (a cold one runs on until
its step vanishes): on the 50 re-plans of ``benchmarks/bench_warm_start.py`` (40 targets) it ended within
0.005 % of the cold bound in 1-90 steps against the cold 229-279 (``docs/performance.md``)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class OneTreeBound:
    """A 1-tree bound and how it was reached.

    Args:
        bound: the best Lagrangian value (a lower bound on every tour of the costs).
        pi: the node multipliers of the last step (the start of a later re-plan).
        steps: subgradient steps taken (one minimum spanning tree each).
        tight: the last 1-tree was a tour (every degree 2), or the bound met ``upper``.
    """

    bound: float
    pi: tuple[float, ...]
    steps: int
    tight: bool


def lagrangian_one_tree(cost: FloatArray, upper: float, *, pi0: FloatArray | None = None,
                        step0: float = 2.0, iterations: int = 300, patience: int = 10,
                        settle_rtol: float = 0.0, settle_steps: int = 15) -> OneTreeBound:
    """The 1-tree bound of symmetric-up-to-a-constant ``cost`` from multipliers ``pi0`` (None: zero).

    Args:
        cost: ``K × K`` leg costs.
        upper: the length of some tour (scales the steps); the search also stops once the
            bound meets it (nothing tighter exists).
        pi0: start multipliers, one per target.
        step0: the first step size (2.0 from zero, :data:`WARM_STEP` from old multipliers).
        iterations: cap on the steps.
        patience: steps without a better bound before the step size is halved.
        settle_rtol: stop once the last ``settle_steps`` steps raised the bound by less than this
            fraction of it (0: never; a cold start runs until its step size vanishes).
        settle_steps: the window of ``settle_rtol``.
    """
    k = cost.shape[0]
    if k < 3:
        b = float(cost[0, 1] + cost[1, 0]) if k == 2 else 0.0
        return OneTreeBound(bound=b, pi=(0.0,) * k, steps=0, tight=True)
    c = 0.5 * (cost + cost.T)
    pi = np.zeros(k) if pi0 is None else np.asarray(pi0, dtype=np.float64).copy()
    if pi.shape != (k,) or not np.all(np.isfinite(pi)):
        raise ValueError("start multipliers not understood.")
    best = -math.inf
    lam = step0
    stall = 0
    steps = 0
    tight = False
    history: list[float] = []
    for _ in range(iterations):
        steps += 1
        cp = c + pi[:, None] + pi[None, :]
        value, deg = _one_tree(cp)
        value -= 2.0 * float(pi.sum())
        if value > best + 1e-12:
            best, stall = value, 0
        else:
            stall += 1
            if stall >= patience:
                lam, stall = lam / 2.0, 0
        g = deg - 2.0
        norm = float(g @ g)
        if norm == 0.0:
            tight = True
            break  # the 1-tree is a tour: the bound is tight
        if lam < 1e-6:
            break
        if pi0 is not None and best >= upper * (1 - 1e-12):
            tight = True
            break  # the tour is proved optimal: no step can raise the bound above it
        history.append(best)
        if settle_rtol > 0 and len(history) > settle_steps and \
                best - history[-1 - settle_steps] <= settle_rtol * abs(best):
            break  # settled: the last steps no longer raise the bound
        pi += lam * max(upper - value, 1e-9 * upper) / norm * g
    return OneTreeBound(bound=best, pi=tuple(float(x) for x in pi), steps=steps, tight=tight)


def _one_tree(cp: FloatArray) -> tuple[float, npt.NDArray[np.float64]]:
    """Cost and node degrees of the cheapest 1-tree (node 0 special)."""
    k = cp.shape[0]
    sub = cp[1:, 1:]
    shift = 1.0 - float(sub.min())  # scipy drops zero entries: make every arc positive
    dense = sub + shift
    np.fill_diagonal(dense, 0.0)
    tree = minimum_spanning_tree(dense).tocoo()
    deg = np.zeros(k)
    np.add.at(deg, tree.row + 1, 1.0)
    np.add.at(deg, tree.col + 1, 1.0)
    value = float(tree.data.sum()) - shift * (k - 2)
    two = np.argsort(cp[0, 1:])[:2] + 1
    value += float(cp[0, two].sum())
    deg[0] = 2.0
    deg[two] += 1.0
    return value, deg
