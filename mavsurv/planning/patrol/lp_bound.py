"""The pass-rate LP: a lower bound on the worst weighted time lag of *every* patrol loop (issue 18 item 4).

Take any loop (any closed walk over the targets, flown again and again), its
period ``T``, its worst weighted lag ``W = max_i w_i · lag_i`` and ``L_i = W / w_i``
(so ``lag_i ≤ L_i``).  Cut the period at the passes: between consecutive
passes it flies a *leg* ``a → b`` (``a = b`` allowed: out and back), which takes
at least ``c_ab`` (the fastest leg, the hold at ``b`` included) or ``ret_a`` when
``a = b``.  Let ``x_ab`` = (legs ``a → b`` per period) / ``T`` and ``y = W · x``.

1. **Time**: the legs fill the period, ``Σ c_ab x_ab ≤ 1``, so ``Σ c_ab y_ab ≤ W``.
2. **Passes**: target ``i`` has ``n_i`` passes, and ``n_i`` intervals summing to
   ``T``, each ``≤ lag_i``: ``n_i ≥ T / lag_i ≥ T w_i / W``.  Its legs out and in
   both number ``n_i``: ``Σ_b y_ib = Σ_a y_ai ≥ w_i``.
3. **Cuts**: for a set ``S`` of targets (neither empty nor all), let ``u`` be
   the heaviest target in ``S`` and ``v`` the heaviest outside.  The loop
   alternates ``a`` times between runs of passes inside ``S`` and runs outside.
   A run inside, with the leg into it and the leg out of it, passes no target
   outside ``S``, so it lies within one revisit interval of ``v``: it lasts at
   most ``L_v``; a run outside with its two legs, at most ``L_u``.  These ``2a``
   pieces cover the period, so ``T ≤ a (L_u + L_v)``, and the legs leaving
   ``S`` per period, ``a``, give ``Σ_{s∈S, t∉S} y_st ≥ W / (L_u + L_v) =
   w_u w_v / (w_u + w_v) =: h(S)``.

So ``W ≥ LP* := min Σ c y`` over ``y ≥ 0`` with 2. and 3.  The LP is solved by
HiGHS (``scipy.optimize.linprog(method="highs")``); the cuts of 3. are added
where the current solution violates them, found by maximum flows between
target pairs (``scipy.sparse.csgraph.maximum_flow``; any set is a valid cut, so an
inexact separation only weakens the bound, never invalidates it).  The value
returned is HiGHS's optimum times ``1 − 1e-7`` (its feasibility tolerance):
rounded down, never up.  It bounds every loop, cell by cell, not only the
planners' visit sequences.
"""

from __future__ import annotations

import time

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

FloatArray = npt.NDArray[np.float64]
_SCALE = 1e6
_SAFETY = 1e-7
_SOURCES = 8
"""Separation tries minimum cuts from the 8 heaviest targets to every other one."""


def rate_lp_bound(cost: FloatArray, weights: FloatArray, ret: FloatArray, *, rounds: int = 30,
                  time_limit_s: float = 5.0) -> float:
    """``LP*`` of the module text (a lower bound on the worst weighted lag of every loop).

    Args:
        cost: leg times ``c_ij`` (s), hold at the destination included (``i ≠ j``).
        weights: target weights.
        ret: quickest way out of target ``i`` and back (s).
        rounds: most cut-separation rounds (fewer cuts: a lower, still valid, bound).
        time_limit_s: stop adding cuts after this long (still valid).
    """
    k = cost.shape[0]
    if k < 2:
        return 0.0
    c = cost.astype(np.float64).copy()
    np.fill_diagonal(c, ret)
    n = k * k
    # balance: out(i) - in(i) = 0; degree: out(i) >= w_i
    a_eq = np.zeros((k, n))
    a_deg = np.zeros((k, n))
    for i in range(k):
        a_eq[i, i * k:(i + 1) * k] += 1.0
        a_eq[i, i::k] -= 1.0
        a_deg[i, i * k:(i + 1) * k] = -1.0
    cuts: list[npt.NDArray[np.float64]] = []
    rhs: list[float] = []
    deadline = time.perf_counter() + time_limit_s
    best = 0.0
    for _ in range(rounds):
        a_ub = np.vstack([a_deg, *cuts]) if cuts else a_deg
        b_ub = np.concatenate([-weights, -np.asarray(rhs)]) if cuts else -weights
        res = linprog(c.ravel(), A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(k), bounds=(0, None),
                      method="highs")
        if res.status != 0:
            break
        best = float(res.fun) * (1.0 - _SAFETY)
        y = np.asarray(res.x).reshape(k, k)
        new = _violated_cuts(y, weights)
        if not new or time.perf_counter() > deadline:
            break
        for s in new:
            row = np.zeros((k, k))
            inside = np.zeros(k, dtype=bool)
            inside[list(s)] = True
            row[np.ix_(inside, ~inside)] = -1.0
            cuts.append(row.ravel())
            rhs.append(_h(weights, inside))
    return best


def _h(weights: FloatArray, inside: npt.NDArray[np.bool_]) -> float:
    """``h(S) = w_u w_v / (w_u + w_v)`` with ``u``, ``v`` the heaviest inside and outside ``S``."""
    wu, wv = float(weights[inside].max()), float(weights[~inside].max())
    return wu * wv / (wu + wv)


def _violated_cuts(y: FloatArray, weights: FloatArray) -> list[frozenset[int]]:
    """Sets ``S`` whose cut constraint ``y`` violates: the source side of a minimum ``u → v`` cut."""
    k = y.shape[0]
    cap = np.floor(np.where(np.eye(k, dtype=bool), 0.0, y) * _SCALE).astype(np.int64)
    graph = csr_matrix(cap)
    order = np.argsort(-weights, kind="stable")[:_SOURCES]
    found: dict[frozenset[int], None] = {}
    for u in order:
        for v in range(k):
            if v == u:
                continue
            need = weights[u] * weights[v] / (weights[u] + weights[v])
            flow = maximum_flow(graph, int(u), int(v))
            if flow.flow_value >= need * _SCALE * (1 - 1e-6):
                continue
            side = _source_side(graph, flow.flow, int(u))
            inside = np.zeros(k, dtype=bool)
            inside[list(side)] = True
            if y[np.ix_(inside, ~inside)].sum() < _h(weights, inside) * (1 - 1e-6):
                found[frozenset(side)] = None
        if len(found) >= 2 * k:
            break
    return list(found)


def _source_side(graph: csr_matrix, flow: csr_matrix, s: int) -> set[int]:
    """Targets reachable from ``s`` in the residual graph of a maximum flow."""
    resid = (graph - flow).toarray()
    seen = {s}
    todo = [s]
    while todo:
        a = todo.pop()
        for b in np.nonzero(resid[a] > 0)[0]:
            if int(b) not in seen:
                seen.add(int(b))
                todo.append(int(b))
    return seen
