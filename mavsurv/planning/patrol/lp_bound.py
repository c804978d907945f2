"""The pass-rate LP: a lower bound on the worst weighted time lag of *every* patrol loop (issue 18 item 4).

**Reduction (no target passed twice in a row).**  If a loop passes target ``i`` at
``p`` and next at ``p'`` with no other target passed in between, cut the walk
between them out (both ends are ``i``'s cell, so it stays a closed walk of the
cell graph) and let the two passes be one.  ``i`` loses its interval ``(p, p']``
and keeps the others unchanged (the one ending at ``p`` and the one starting at
``p'`` do not contain the cut); every interval of another target that contained
the cut gets shorter by ``p' − p``; no interval grows.  So the loop without the
repeat is at least as good, and repeating this ends (a period has finitely many
passes) in a loop with no target passed twice in a row.  The optimum over every
loop is therefore reached (as an infimum) by such loops, and a bound valid for
them is valid for all.

Take such a loop, its period ``T``, its worst weighted lag ``W = max_i w_i ·
lag_i`` and ``L_i = W / w_i`` (so ``lag_i ≤ L_i``).  Cut the period at the passes:
between consecutive passes it flies a *leg* ``a → b`` with ``a ≠ b``, which takes at
least ``c_ab`` (the fastest leg, the hold at ``b`` included).  Let ``x_ab`` = (legs
``a → b`` per period) / ``T`` and ``y = W · x``.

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

4. **Shuttles** (with a known bound ``W ≥ F``, e.g. :func:`.bounds.patrol_bound`).
   *Fastest legs*: a leg flown slower than ``c_ab`` can be replaced by a fastest path
   from ``a`` to ``b`` (holding at any target cell it crosses: extra passes only split
   intervals); no interval grows, so again such loops reach the optimum, and with the
   first reduction (applied after: it keeps the remaining legs) every leg takes
   exactly ``c_ab``.  Then an interval of ``i`` that is a *shuttle* ``i → j → i``
   lasts ``ρ_ij = c_ij + c_ji``.  With ``s_ij`` such shuttles per period, the other
   ``n_i − Σ_j s_ij`` intervals of ``i`` last at most ``L_i`` each and fill the rest
   of the period: ``(n_i − Σ_j s_ij) L_i ≥ T − Σ_j s_ij ρ_ij``, i.e. (times ``w_i / T``,
   ``σ = W s / T``) ``Σ_b y_ib ≥ w_i + Σ_j σ_ij (1 − w_i ρ_ij / W)``.  The coefficient
   is ``≥ a_ij := max(0, 1 − w_i ρ_ij / F)`` (``W ≥ F``, and ``W ≥ w_i ρ_ij`` as some
   interval of ``i`` holds a pass of ``j``), so with ``a_ij`` in its place the
   inequality still holds.  A pass of ``j`` entered from ``i`` and left to ``i`` is the
   middle of a shuttle of ``i``; of the ``n_j`` passes of ``j``, ``y_ij``'s share come
   from ``i`` and ``y_ji``'s leave to ``i``, so ``σ_ij ≥ y_ij + y_ji − Σ_b y_jb`` (and
   ``σ ≥ 0``).  Without item 4 the LP met a heavy target's pass rate by shuttling it
   with a close neighbour, passes no good loop spends.

5. **Cuts with time** (with the fastest legs of 4. and ``W ≥ F``).  For a set ``S`` as in 3.
   and its heaviest ``u``: an interval of ``u`` that passes a target outside ``S`` holds a
   whole run outside (it starts and ends at ``u ∈ S``), so at most ``a`` intervals of ``u`` do,
   each ``≤ L_u``; the others pass targets of ``S`` only, so they lie in the time of the legs
   with both ends in ``S``, ``I_S = Σ_{s,t∈S} c_st · (legs s → t per period)``.  Hence
   ``T ≤ a L_u + I_S``, i.e. (over ``T``, times ``w_u``)
   ``Σ_{s∈S, t∉S} y_st ≥ w_u (1 − Σ_{s,t∈S} c_st y_st / W) ≥ w_u − (w_u / F) Σ_{s,t∈S} c_st y_st``;
   the same for the complement of ``S`` and its heaviest ``v`` (its out-crossings are ``a``
   too).  So the time a loop spends circling inside a cluster does not count towards the
   passes its heaviest target needs while the loop is away.

So ``W ≥ LP* := min Σ c y`` over ``y ≥ 0`` on the legs ``a ≠ b`` (and ``σ ≥ 0``) with 2.–5.  The
reduction is what keeps out the legs ``i → i`` (out of ``i``'s cell and back, ``ret_i``):
the LP before it (``self_legs=True``, kept for the benchmark's comparison) let a heavy
target meet its pass rate by such cheap out-and-back legs, which no good loop flies
(measured: the LP rose by 1.15–1.31 × on the 20-target and 1.19–1.37 × on the
40-target weighted maps, ``benchmarks/bench_patrol_passes.py``).  The LP is solved by
HiGHS (``scipy.optimize.linprog(method="highs")``).  The rows of 3. and 5. are added
where the current solution violates them, on the sets of a Gomory–Hu tree of the
solution (Gusfield's algorithm, ``scipy.sparse.csgraph.maximum_flow``); any set gives
valid rows, so an inexact or capped separation only weakens the bound, never
invalidates it.  The value returned is HiGHS's optimum times ``1 − 1e-7`` (its
feasibility tolerance): rounded down, never up.  It bounds every loop, cell by cell,
not only the planners' visit sequences.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.optimize import linprog
from scipy.sparse import coo_matrix, csr_matrix, hstack, vstack
from scipy.sparse.csgraph import maximum_flow

from mavsurv.planning.patrol.bounds import patrol_bound

FloatArray = npt.NDArray[np.float64]
_SCALE = 1e6
_SAFETY = 1e-7
PLAN_ROUNDS = 12
"""Cut rounds of the LP in the default plan up to 50 targets (a fixed count, so the bound does not depend on
the machine); beyond, 4: at 100 targets 12 rounds took 7.2 s for a bound 1.0004 × that of 4 rounds in 4.3 s."""


def plan_rounds(k: int) -> int:
    """Cut rounds of the LP in the default plan for ``k`` targets (see :data:`PLAN_ROUNDS`)."""
    return PLAN_ROUNDS if k <= 50 else 4


MEMORY_SETS_PER_TARGET = 3
"""A plan keeps at most this many cut sets per target for a re-plan (:attr:`RateLP.sets`): every set, as
chains of re-plans would grow the LP, or only the binding ones, which left a re-plan after a weight change
0.2 % below the cold bound (seed 0 of ``benchmarks/bench_warm_start.py``; all sets: above it)."""


#: What a plan's patrol bound is made of (a cold plan and a warm re-plan alike).
PLAN_BOUND_SOURCE = "patrol bound over every loop: round trips, triples, windows, intervals, pass counts, pass-rate LP"


@dataclass(frozen=True, slots=True)
class BoundMemory:
    """What a plan's patrol bound computed that a re-plan can start from (by target index).

    Attributes:
        cut_sets: the pass-rate LP's cut sets (:attr:`RateLP.sets`).
        windows: the window bound's 1-tree multipliers per weight level (:func:`.bounds.window_bound`'s
            ``out``: ``K + 1`` numbers each, the dummy node's first).

    ``lp_solves`` is how many LPs HiGHS solved for the bound (a figure of the work, not reused).
    Either only speeds the bound up: any set gives valid cut rows and any multipliers a valid 1-tree
    bound, so a re-plan's bound from an old plan's memory is a bound of the new map.
    """

    cut_sets: tuple[frozenset[int], ...] = ()
    windows: dict[float, FloatArray] = field(default_factory=dict)
    lp_solves: int = 0


def plan_bounds(cost: FloatArray, weights: FloatArray, ret: FloatArray, tour_low: float,
                tour_len: float, memory: BoundMemory | None = None) -> tuple[float, float, BoundMemory]:
    """A plan's two patrol bounds: (combinatorial :func:`.bounds.patrol_bound`, the pass-rate LP on top of it).

    The plan reports the larger (:data:`PLAN_BOUND_SOURCE`); the learner's model keeps the first.
    ``memory``: start from an old plan's (a warm re-plan); the third value is this plan's, to keep.
    """
    windows: dict[float, FloatArray] = {}
    floor = patrol_bound(cost, weights, ret, tour_low, tour_len, window_start=None if memory is None else
                         memory.windows, window_out=windows)
    lp = rate_lp(cost, weights, ret, floor=floor, rounds=plan_rounds(cost.shape[0]),
                 seed_sets=() if memory is None else memory.cut_sets)
    return floor, lp.bound, BoundMemory(cut_sets=lp.sets, windows=windows, lp_solves=lp.solves)


def rate_lp_bound(cost: FloatArray, weights: FloatArray, ret: FloatArray, *, self_legs: bool = False,
                  floor: float = 0.0, rounds: int = 30, time_limit_s: float | None = None) -> float:
    """``LP*`` of the module text (a lower bound on the worst weighted lag of every loop); see :func:`rate_lp`."""
    return rate_lp(cost, weights, ret, self_legs=self_legs, floor=floor, rounds=rounds, time_limit_s=time_limit_s).bound


@dataclass(frozen=True, slots=True)
class RateLP:
    """A solved pass-rate LP.

    Attributes:
        bound: ``LP*`` rounded down (a lower bound on every loop's worst weighted lag).
        sets: the target sets (indices) of its cut rows, those binding at its last solve (or added after
            it) first, at most :data:`MEMORY_SETS_PER_TARGET` per target: any set's rows are valid on any
            map, so a re-plan starts from them (``seed_sets``) and needs fewer rounds.
        solves: how many LPs HiGHS solved.
    """

    bound: float
    sets: tuple[frozenset[int], ...]
    solves: int


def rate_lp(cost: FloatArray, weights: FloatArray, ret: FloatArray, *, self_legs: bool = False,
            floor: float = 0.0, rounds: int = 30, time_limit_s: float | None = None,
            seed_sets: Sequence[frozenset[int]] = ()) -> RateLP:
    """``LP*`` of the module text (a lower bound on the worst weighted lag of every loop).

    Args:
        cost: leg times ``c_ij`` (s), hold at the destination included (``i ≠ j``).
        weights: target weights.
        ret: quickest way out of target ``i`` and back (s); used only with ``self_legs``.
        self_legs: also allow legs ``i → i`` at ``ret_i`` (the weaker LP before the reduction).
        floor: a lower bound ``F`` already proved for every loop; ``> 0`` (and no ``self_legs``) adds
            the shuttle terms of item 4 and the cuts with time of item 5.
        rounds: most cut-separation rounds (fewer cuts: a lower, still valid, bound).
        time_limit_s: stop adding cuts after this long (still valid; None: only ``rounds``).
        seed_sets: target sets whose rows (items 3 and 5) are in the LP from its first solve, violated or
            not (a warm re-plan: the old plan's :attr:`RateLP.sets`); sets that are empty or hold every
            target are skipped.
    """
    k = cost.shape[0]
    if k < 2:
        return RateLP(bound=0.0, sets=(), solves=0)
    legs = [(a, b) for a in range(k) for b in range(k) if a != b or self_legs]
    src = np.array([a for a, _ in legs])
    dst = np.array([b for _, b in legs])
    c = np.where(src == dst, ret[src], cost[src, dst]).astype(np.float64)
    m = len(legs)
    col = np.arange(m)
    out_of = coo_matrix((np.ones(m), (src, col)), shape=(k, m)).tocsr()
    into = coo_matrix((np.ones(m), (dst, col)), shape=(k, m)).tocsr()
    a_eq = out_of - into  # balance: out(i) - in(i) = 0
    deg = -out_of  # out(i) >= w_i
    extra: list[csr_matrix] = []
    if floor > 0 and not self_legs:  # item 4: sigma_ij, one per leg i -> j, after the legs
        a = np.maximum(0.0, 1.0 - weights[src] * (cost[src, dst] + cost[dst, src]) / floor)
        deg = hstack([deg, coo_matrix((a, (src, col)), shape=(k, m))]).tocsr()  # -out(i) + sum a sigma <= -w_i
        back = np.array([dst[q] * (k - 1) + (src[q] if src[q] < dst[q] else src[q] - 1) for q in range(m)])
        pair = coo_matrix((np.ones(2 * m), (np.r_[col, col], np.r_[col, back])), shape=(m, m)).tocsr()
        extra = [hstack([pair - out_of[dst, :], -coo_matrix((np.ones(m), (col, col)), shape=(m, m))]).tocsr()]
        c = np.concatenate([c, np.zeros(m)])
        a_eq = hstack([a_eq, csr_matrix((k, m))]).tocsr()
    width = len(c)
    cuts: list[csr_matrix] = []
    rhs: list[float] = []
    row_sets: list[frozenset[int]] = []
    kept: dict[frozenset[int], None] = {}  # the memory: sets with a binding row at the last solve, or added after

    def add(rows: list[tuple[npt.NDArray[np.intp], FloatArray, float, frozenset[int]]]) -> None:
        for q, coef, bound, s in rows:
            cuts.append(csr_matrix((-coef, (np.zeros(len(q), dtype=np.int64), q)), shape=(1, width)))
            rhs.append(bound)
            row_sets.append(s)
            kept[s] = None

    seeds = [s for s in dict.fromkeys(seed_sets) if 0 < len(s) < k and all(0 <= i < k for i in s)]
    add(_rows(seeds, src, dst, c[:m], weights, floor if not self_legs else 0.0))
    deadline = None if time_limit_s is None else time.perf_counter() + time_limit_s
    best = 0.0
    solves = 0
    for _ in range(rounds):
        a_ub = vstack([deg, *extra, *cuts]).tocsr()  # degrees, shuttles, cuts (3., 5.)
        b_ub = np.concatenate([-weights, np.zeros(m * len(extra)), -np.asarray(rhs, dtype=np.float64)])
        res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(k), bounds=(0, None), method="highs")
        solves += 1
        if res.status != 0:
            break
        best = float(res.fun) * (1.0 - _SAFETY)
        duals = np.asarray(res.ineqlin.marginals)[len(weights) + m * len(extra):]
        kept = {row_sets[r]: None for r in np.nonzero(np.abs(duals) > 1e-12)[0]}
        y = np.zeros((k, k))
        y[src, dst] = np.asarray(res.x)[:m]
        leg_y = np.asarray(res.x)[:m]
        new = [(q, coef, bound, s) for q, coef, bound, s in
               _rows(_cut_sets(y), src, dst, c[:m], weights, floor if not self_legs else 0.0)
               if float(coef @ leg_y[q]) < bound * (1 - 1e-6)]  # only the rows the solution violates
        if not new or (deadline is not None and time.perf_counter() > deadline):
            break
        add(new)
    pool = [*kept, *(s for s in dict.fromkeys(row_sets) if s not in kept)]  # the binding ones first
    return RateLP(bound=best, sets=tuple(pool[:MEMORY_SETS_PER_TARGET * k]), solves=solves)


def _h(weights: FloatArray, inside: npt.NDArray[np.bool_]) -> float:
    """``h(S) = w_u w_v / (w_u + w_v)`` with ``u``, ``v`` the heaviest inside and outside ``S``."""
    wu, wv = float(weights[inside].max()), float(weights[~inside].max())
    return wu * wv / (wu + wv)


def _rows(sets: Sequence[frozenset[int]], src: npt.NDArray[np.intp], dst: npt.NDArray[np.intp], c: FloatArray,
          weights: FloatArray, floor: float) -> list[tuple[npt.NDArray[np.intp], FloatArray, float, frozenset[int]]]:
    """The rows ``Σ coef · y[q] ≥ bound`` of items 3 and 5 over ``sets``, each with its set."""
    k = len(weights)
    out: list[tuple[npt.NDArray[np.intp], FloatArray, float, frozenset[int]]] = []
    for s in sets:
        inside = np.zeros(k, dtype=bool)
        inside[list(s)] = True
        cross = np.nonzero(inside[src] & ~inside[dst])[0]
        out.append((cross, np.ones(len(cross)), _h(weights, inside), s))
        if floor > 0:  # item 5, for S and for its complement
            for part in (inside, ~inside):
                heavy = float(weights[part].max())
                internal = np.nonzero(part[src] & part[dst])[0]
                out.append((np.r_[cross, internal], np.r_[np.ones(len(cross)), heavy * c[internal] / floor], heavy, s))
    return out


def _cut_sets(y: FloatArray) -> list[frozenset[int]]:
    """The source sides of a Gomory–Hu tree of ``y + yᵀ``: a minimum cut for every pair of targets.

    At the LP's solution the legs into and out of every set balance, so a set's out-crossing is half
    its cut in the symmetric graph ``y + yᵀ``; Gusfield's algorithm (``k − 1`` maximum flows,
    ``scipy.sparse.csgraph.maximum_flow``) gives the sets.  Every row built on them is checked
    against ``y`` itself before it is added.
    """
    k = y.shape[0]
    sym = np.where(np.eye(k, dtype=bool), 0.0, y + y.T)
    graph = csr_matrix(np.floor(sym * _SCALE).astype(np.int32 if sym.max() * _SCALE < 2**30 else np.int64))
    parent = [0] * k
    found: dict[frozenset[int], None] = {}
    for s in range(1, k):
        t = parent[s]
        flow = maximum_flow(graph, s, t)
        side = _source_side(graph, flow.flow, s)
        for i in range(s + 1, k):
            if i in side and parent[i] == t:
                parent[i] = s
        found[frozenset(side)] = None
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
