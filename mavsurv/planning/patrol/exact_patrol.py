"""Exact patrol search: depth-first branch and bound over cyclic visit sequences (the ``patrol`` baseline).

Every cyclic visit sequence of at most ``max_passes`` passes that starts at
target 0 (any loop can be rotated so) is enumerated implicitly; a prefix is cut
when :meth:`.prefix.PatrolModel.bound` reaches the best sequence found (children
are tried best bound first).  The result is the optimum over those sequences,
with the fastest legal legs between passes.

Limits (``docs/patrol.md``): at most :data:`MAX_TARGETS` targets and
``max_passes`` passes per loop (default ``2 K``); the tree has up to
``(K−1)^max_passes`` leaves, so the cost grows steeply with both.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from mavsurv.planning.patrol.patrol_learner import objective
from mavsurv.planning.patrol.prefix import PatrolModel, Prefix

MAX_TARGETS = 6
"""Largest patrol the exact search accepts."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ExactPatrolResult:
    """The optimal sequence within ``max_passes`` passes.

    Args:
        seq: the sequence (cyclic, from target 0).
        value: its worst weighted (model) lag.
        nodes: prefixes expanded.
        complete: the search finished (False: ``time_limit_s`` ran out; ``value`` is the best found).
    """

    seq: tuple[int, ...]
    value: float
    nodes: int
    complete: bool


def exact_patrol(model: PatrolModel, incumbent: tuple[int, ...], time_limit_s: float = 600.0) -> ExactPatrolResult:
    """The best cyclic visit sequence of ``model`` (see the module text).

    Args:
        model: leg times, weights, bounds and ``max_passes``.
        incumbent: a feasible sequence to start from (e.g. the optimal tour).
        time_limit_s: give up (``complete=False``) after this long.
    """
    if model.k > MAX_TARGETS:
        raise ValueError(f"{model.k} targets: the exact patrol search is limited to {MAX_TARGETS}.")
    best_seq, best = tuple(incumbent), objective(incumbent, model)
    nodes = 0
    deadline = time.perf_counter() + time_limit_s
    stack: list[Prefix] = [model.root()]
    while stack:
        p = stack.pop()
        nodes += 1
        if nodes % 4096 == 0 and time.perf_counter() > deadline:
            return ExactPatrolResult(seq=best_seq, value=best, nodes=nodes, complete=False)
        if model.bound(p) >= best - 1e-9 * best:
            continue
        close = model.close_value(p)
        if close < best - 1e-9 * best:
            best, best_seq = close, p.seq
        kids = []
        for j in range(model.k):
            if j != p.seq[-1]:
                c = model.child(p, j)
                b = model.bound(c)
                if b < best - 1e-9 * best and math.isfinite(b):
                    kids.append((b, j, c))
        kids.sort(key=lambda x: (-x[0], -x[1]))  # the stack pops the best bound first
        stack.extend(c for _, _, c in kids)
    return ExactPatrolResult(seq=best_seq, value=best, nodes=nodes, complete=True)
