"""Lower bounds that certify a loop's quality.

``tour``: Held–Karp's Lagrangian 1-tree bound (Held & Karp 1970).  A 1-tree is a
spanning tree of targets 1..K−1 plus the two cheapest edges at target 0; every
tour is a 1-tree, so the cheapest 1-tree is a bound.  Node penalties ``π``
(cost ``c_ij + π_i + π_j``, bound ``− 2 Σ π``) are raised by subgradient steps
where a node has degree > 2.  The spanning trees come from
``scipy.sparse.csgraph.minimum_spanning_tree``.

``patrol`` (time lags in seconds, leg times ``c`` with holds, weights ``w``); for
*every* loop, not only the planners' sequences:

* some revisit interval of target ``i`` contains a pass over each other target
  ``j``, so ``lag_i ≥ c_ij + c_ji``: ``W ≥ max_i w_i · max_j (c_ij + c_ji)``;
* **triples** (:func:`triple_bound`): a pass of target ``u`` lies in some revisit
  interval ``I`` of ``i``.  Either ``I`` also holds a pass of ``j``, and then
  ``lag_i ≥ tri(i, u, j)``, the quicker closed walk ``i → u → j → i`` or
  ``i → j → u → i``; or it holds none, and then ``I`` lies inside one interval of
  ``j`` that runs ``j → i → … u … → i → j``: ``lag_j ≥ c_ji + c_iu + c_ui + c_ij``.
  So ``W ≥ min(w_i · tri, w_j · (c_ji + c_iu + c_ui + c_ij))`` for every triple;
* **windows** (:func:`window_bound`): every closed time window of length
  ``W / ω`` holds a pass of each target of weight ``≥ ω``, so the drone flies a
  Hamiltonian path through them inside it: ``W ≥ ω · HP(H_ω)``; cut into ``m``
  sub-windows, each holds the targets of weight ``≥ mω``, and every lighter target
  of ``H_ω`` adds at least its cheapest removal ``δ_x``; opened just after a pass of
  ``i ∈ H_ω``, it also holds ``i``'s next pass (a walk from ``i`` through ``H_ω`` and
  ``i`` again);
* **intervals** (:func:`interval_bound`): the triples' argument with all other
  targets at once: the interval of ``i`` that holds a pass of ``u`` is a closed walk
  through the targets passed in it, and every target not passed in it has an interval
  around it;
* a loop of period ``T`` that passes ``i`` ``n_i`` times has ``lag_i ≥ T / n_i``
  and ``T ≥ Σ_i n_i · m_i`` (``m_i``: the cheapest leg out of ``i``), and ``T ≥``
  the tour bound: :func:`patrol_bound` finds the smallest ``W`` for which integer
  pass counts ``n_i ≥ w_i T / W`` fit, by bisection.

The plan reports the larger of :func:`patrol_bound` and the pass-rate LP of
:mod:`.lp_bound` (legs per period as variables, solved by HiGHS), which takes this
bound as its known floor for the shuttle terms.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from mavsurv.errors import MavsurvError
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.planning.patrol.multipliers import lagrangian_one_tree

FloatArray = npt.NDArray[np.float64]
BOUND_RTOL = 1e-9
"""Relative float tolerance of :func:`check_bound` (sums of the same legs in another order)."""


class InvalidBoundError(MavsurvError):
    """A lower bound above the value it certifies: a defect of the planner, never hidden (exit 1)."""


def check_bound(lower: float, value: float, source: str) -> float:
    """Return ``lower`` unchanged, or raise :class:`InvalidBoundError` when it exceeds ``value``.

    No clamp: a bound above the value it certifies is a bug in the bound, and printing it as
    ``gap 0.00 %`` would read as a proof of optimality.
    """
    if not math.isfinite(lower) or lower > value + BOUND_RTOL * max(1.0, abs(value)):
        raise InvalidBoundError(f"internal error: lower bound {lower:.6f} ({source}) exceeds the value "
                                f"{value:.6f} it certifies; please report this map")
    return lower


def one_tree_bound(cost: FloatArray, upper: float, iterations: int = 300) -> float:
    """Held–Karp's Lagrangian 1-tree lower bound on the shortest tour of symmetric ``cost``.

    Args:
        cost: symmetric ``K × K`` costs.
        upper: the length of some tour (scales the subgradient steps).
        iterations: subgradient steps.
    """
    return lagrangian_one_tree(cost, upper, iterations=iterations).bound


def triple_bound(cost: FloatArray, weights: FloatArray) -> float:
    """The largest triple bound (module text) over ordered triples ``(i, j, u)`` of distinct targets.

    ``O(K³)`` time, ``O(K²)`` memory (one ``i`` at a time).
    """
    k = cost.shape[0]
    best = 0.0
    if k < 3:
        return best
    eye = np.eye(k, dtype=bool)
    for i in range(k):
        ci_out, ci_in = cost[i], cost[:, i]  # c_i., c_.i
        # rows j, columns u
        tri = np.minimum(ci_out[None, :] + cost.T + ci_in[:, None],  # i -> u -> j -> i
                         ci_out[:, None] + cost + ci_in[None, :])  # i -> j -> u -> i
        inside = (ci_in[:, None] + ci_out[:, None]) + (ci_out + ci_in)[None, :]  # c_ji + c_ij + c_iu + c_ui
        val = np.minimum(weights[i] * tri, weights[:, None] * inside)
        bad = eye.copy()
        bad[i, :] = True
        bad[:, i] = True
        val[bad] = -np.inf
        best = max(best, float(val.max()))
    return best


INTERVAL_ROOTS = 6
""":func:`interval_bound` tries the 6 heaviest targets as ``i``, each with its 4 farthest ``u``."""


def interval_bound(cost: FloatArray, weights: FloatArray, tour_lower: float) -> float:
    """``max_{i,u} min_θ g_iu(θ)``: the triple bound's argument with every other target at once.

    Proof.  Fix targets ``i ≠ u``.  A pass of ``u`` lies in some revisit interval ``I`` of
    ``i``; let ``V`` be the other targets passed during ``I``.  ``I`` is a closed walk from
    ``i`` through ``u`` and ``V``, so ``|I| ≥ τ(V)``, the shortest closed tour through
    ``{i, u} ∪ V`` (legs ``c``, holds included), and ``W ≥ w_i τ(V)``.  A target ``j ∉ V``
    is not passed during ``I``, so one interval of ``j`` holds ``I`` and the legs from ``j``
    to ``i`` and back: ``W ≥ w_j (c_ji + τ(V) + c_ij)``.  Let ``θ`` be the largest weight
    outside ``V`` (0 if none): ``V`` holds every target heavier than ``θ``, so ``τ(V) ≥
    τ_θ := τ({j : w_j > θ})``, and some ``j ∉ V`` weighs ``θ``, so ``W ≥ g(θ) :=
    max(w_i τ_θ, θ (r_θ + τ_θ))`` with ``r_θ`` the least ``c_ji + c_ij`` over targets of
    weight ``θ``.  ``V`` is not known: ``W ≥ min_θ g(θ)``.  ``τ_θ`` is exact (Held–Karp)
    while ``{i, u} ∪ V_θ`` has at most 12 targets; beyond, the largest ``τ`` of a smaller set
    (``τ`` grows with the set) and, for ``θ = 0`` (every target), ``tour_lower``.
    """
    k = cost.shape[0]
    best = 0.0
    for i in np.argsort(-weights, kind="stable")[:INTERVAL_ROOTS]:
        for u in np.argsort(-(cost[i] + cost[:, i]), kind="stable")[:4]:
            if u == i:
                continue
            others = [j for j in range(k) if j not in (i, u)]
            g: list[float] = []
            tau = 0.0
            for theta in sorted({float(weights[j]) for j in others} | {0.0}, reverse=True):
                heavier = [j for j in others if weights[j] > theta]
                if theta == 0.0:
                    tau = max(tau, tour_lower)
                    g.append(float(weights[i]) * tau)
                    continue
                if len(heavier) + 2 <= 12:
                    nodes = [int(i), int(u), *heavier]
                    tau = max(tau, float(cost[i, u] + cost[u, i]) if len(nodes) == 2
                              else held_karp(cost[np.ix_(nodes, nodes)]).length)
                r = min(float(cost[j, i] + cost[i, j]) for j in others if weights[j] == theta)
                g.append(max(float(weights[i]) * tau, theta * (r + tau)))
            best = max(best, min(g) if g else 0.0)
    return best


WINDOW_EXACT = 13
"""Up to this many targets of weight ``≥ ω`` the window bound's path is exact (Held–Karp), beyond a 1-tree bound."""


def window_bound(cost: FloatArray, weights: FloatArray, min_return: FloatArray, *,
                 start: Mapping[float, FloatArray] | None = None, out: dict[float, FloatArray] | None = None) -> float:
    """``max ω · (m · HP(H_mω) + Σ_{x ∈ H_ω∖H_mω} (passes of x) · δ_x)`` over ``ω``, ``m ≥ 1`` (every loop).

    Proof.  Let ``W`` be the loop's worst weighted lag and ``H_θ`` the targets of weight
    ``≥ θ``; each ``h ∈ H_θ`` has ``lag_h ≤ W / w_h ≤ W / θ``.  A half-open window
    ``(a, a + W / θ]`` holds a pass of every ``h ∈ H_θ``: the last pass ``s ≤ a`` is followed
    by the next at ``s' ≤ s + lag_h ≤ a + W / θ``, and ``s' > a``.  Cut a window of length
    ``Λ = W / ω`` into ``m`` such sub-windows of length ``W / (mω)``; choose in each one
    pass of every target of ``H_mω``; an other ``x ∈ H_ω`` has a pass in each of
    ``n_x = ⌊w_x / ω⌋`` disjoint half-open windows of length ``W / w_x`` inside ``Λ``:
    choose those ``n_x`` passes, each counted in the sub-window it lies in; or else, as
    any ``g = ⌈mω / w_x⌉`` consecutive sub-windows span at least ``lag_x``, one pass in each
    of ``n'_x = ⌊m / g⌋`` disjoint groups of ``g``: never two in one sub-window.  From the arrival at one chosen pass
    ``a`` to the arrival at the next ``b`` the drone holds at ``a`` and flies to ``b``,
    holding at every target cell on the way: at least ``c_ab`` (which counts the hold at
    ``b``; every hold is ``hold_s``).  So each sub-window lasts at least the cost of the
    path through its chosen passes, and the ``m`` of them at most ``Λ``.  Take out the
    ``x`` of a sub-window's path one at a time (``H_mω`` is not empty, so the path keeps
    another pass): between neighbours ``a ≠ b`` the path gets shorter by ``c_ax + c_xb −
    c_ab``, at an end by one leg: each ``≥ δ_x`` := the least of these over ``a, b ∈ H_ω``;
    between two passes of ``x`` itself (only in the first choice) by ``c_xx ≥ ret_x``.
    What is left passes every target of ``H_mω``: at least ``HP(H_mω)``, its cheapest
    Hamiltonian path.  Hence ``W / ω ≥ m · HP(H_mω) + Σ max(n_x min(δ_x, ret_x), n'_x δ_x)``
    (the choice is made per target).  (``m = 1``: ``W ≥ ω ·
    HP(H_ω)``.)  ``HP`` is computed on ``min(c, cᵀ)`` (a path costs at least that in
    either direction) as the optimal tour through ``H_θ`` and a dummy node at cost 0 from
    and to everything: Held–Karp up to :data:`WINDOW_EXACT` targets, else the Lagrangian
    1-tree bound on that tour (:func:`one_tree_bound`, itself a lower bound).

    ``start``: per weight level ``θ``, 1-tree multipliers to start ``HP(H_θ)`` from (a re-plan: the
    old plan's ``out``; any multipliers give a valid bound); ``out`` receives this run's, per level,
    as ``K + 1`` numbers (the dummy node's first, then one per target; 0 outside ``H_θ``).
    """
    levels = sorted({float(x) for x in weights})
    paths = {}
    for theta in levels:
        h = np.nonzero(weights >= theta)[0]
        paths[theta], pi = _path_bound(cost, h, None if start is None else start.get(theta))
        if out is not None and pi is not None:
            full = np.zeros(len(weights) + 1)
            full[np.r_[0, 1 + h]] = pi
            out[theta] = full
    best = 0.0
    for omega in levels:
        h_om = np.nonzero(weights >= omega)[0]
        if len(h_om) < 2:
            continue
        delta = {int(x): _removal(cost, int(x), h_om) for x in h_om}
        for m in range(1, int(float(weights.max()) // omega) + 1):
            top = np.nonzero(weights >= m * omega)[0]
            if len(top) == 0:
                break
            theta = min(t for t in levels if t >= m * omega)
            rest = sum(max(math.floor(weights[x] / omega) * min(delta[int(x)], float(min_return[x])),
                           m // math.ceil(m * omega / weights[x] - 1e-12) * delta[int(x)])
                       for x in h_om if weights[x] < m * omega)
            best = max(best, omega * (m * paths[theta] + rest))
        if len(h_om) <= WINDOW_EXACT:
            best = max(best, omega * _rooted_path(cost, h_om, min_return))
    return best


ROOTED_STARTS = 6
"""How many start targets :func:`_rooted_path` tries (the ones farthest from the others)."""


def _rooted_path(cost: FloatArray, h: npt.NDArray[np.intp], min_return: FloatArray) -> float:
    """``max_i`` over some ``i ∈ h``: the cheapest walk from ``i`` through every other target of ``h`` and ``i`` again.

    Valid in :func:`window_bound`'s argument with ``m = 1`` and the window opened just after a
    pass of ``i`` at ``s``: ``(s, s + W / ω]`` holds a pass of every other ``h`` and the next
    pass of ``i`` (``lag_i ≤ W / ω``), so the walk from the arrival at ``i`` through those
    passes, in time order, lasts at most ``W / ω``.  Exact by Held–Karp on the directed legs,
    ``i`` again reached from ``i`` itself in ``≥ ret_i``, the walk ending anywhere (closing legs 0).
    """
    far = np.argsort(-cost[np.ix_(h, h)].sum(axis=1), kind="stable")[:ROOTED_STARTS]
    best = 0.0
    for q in far:
        i = int(h[q])
        nodes = [i, *(int(x) for x in h if x != i), i]  # start, the others, i again
        n = len(nodes)
        m = np.zeros((n, n))
        for a in range(n):
            for b in range(1, n):
                if a != b:
                    m[a, b] = min_return[i] if nodes[a] == nodes[b] else cost[nodes[a], nodes[b]]
        m[:, 0] = 0.0  # the walk ends anywhere
        best = max(best, held_karp(m).length)
    return best


WINDOW_WARM_STEP = 0.1
"""The first step of a window 1-tree started from an old plan's multipliers (patience 3, settled at 1e-4).

Its steps are scaled by an arbitrary tour, about 3.5 × the bound, so the cold start's first step (2.0)
throws old multipliers away: measured (40 targets, seed 0 of ``benchmarks/bench_warm_start.py``, a target
added, moved, removed and a no-fly block, 12 weight levels), from the old multipliers with steps of 2.0
no step improved on the start (0.93-1.02 × the cold 100-step bound); with 0.1 every level ended at
1.0002-1.10 × the cold bound, in 17-100 steps against its 100."""


def _path_bound(cost: FloatArray, h: npt.NDArray[np.intp],
                start: FloatArray | None = None) -> tuple[float, FloatArray | None]:
    """A lower bound on the cheapest Hamiltonian path through targets ``h`` (see :func:`window_bound`).

    With the 1-tree (beyond :data:`WINDOW_EXACT` targets) also its last multipliers (dummy first, then
    ``h``'s), else None.  ``start``: ``K + 1`` multipliers to start from (``window_bound``'s ``out``
    of an old plan), read at the dummy and at ``h``.
    """
    if len(h) < 2:
        return 0.0, None
    sub = cost[np.ix_(h, h)]
    aug = np.zeros((len(h) + 1, len(h) + 1))
    aug[1:, 1:] = np.minimum(sub, sub.T)
    np.fill_diagonal(aug, 0.0)
    if len(h) <= WINDOW_EXACT:
        return held_karp(aug).length, None
    some_tour = float(sum(aug[q, (q + 1) % len(aug)] for q in range(len(aug))))
    if start is None or start.shape != (cost.shape[0] + 1,):  # any step's best is a bound; 100 keep it quick
        ot = lagrangian_one_tree(aug, some_tour, iterations=100)
    else:  # from old multipliers: small steps (the tour that scales them is poor), stop once settled
        ot = lagrangian_one_tree(aug, some_tour, pi0=start[np.r_[0, 1 + h]], iterations=100, step0=WINDOW_WARM_STEP,
                                 patience=3, settle_rtol=1e-4)
    return ot.bound, np.asarray(ot.pi)


def _removal(cost: FloatArray, x: int, h: npt.NDArray[np.intp]) -> float:
    """``δ_x``: the least a path through targets of ``h`` gets shorter when ``x`` is taken out of it."""
    s = h[h != x]
    ends = min(float(cost[s, x].min()), float(cost[x, s].min()))
    if len(s) < 2:
        return ends
    mid = cost[s, x][:, None] + cost[x, s][None, :] - cost[np.ix_(s, s)]
    np.fill_diagonal(mid, np.inf)
    return min(ends, float(mid.min()))


def patrol_bound(cost: FloatArray, weights: FloatArray, min_return: FloatArray, tour_lower: float,
                 tour_upper: float, *, windows: bool = True, window_start: Mapping[float, FloatArray] | None = None,
                 window_out: dict[float, FloatArray] | None = None) -> float:
    """A lower bound on the largest weighted time lag of any patrol loop.

    Args:
        cost: leg times ``c_ij`` (s), holds included.
        weights: target weights.
        min_return: per target, the quickest way out and back to it without another
            target in between (``2 · cell / speed + hold``), for consecutive passes.
        tour_lower: a lower bound on the loop period (a tour bound on ``cost``).
        tour_upper: the period of some tour (caps the bisection).
        windows: include :func:`window_bound` and :func:`interval_bound` (False: the bound before
            issue 18, for the benchmark).
        window_start: :func:`window_bound`'s ``start`` (a re-plan: the old plan's multipliers).
        window_out: :func:`window_bound`'s ``out`` (this run's multipliers, to keep).
    """
    k = cost.shape[0]
    off = cost + np.diag(np.full(k, np.inf))
    round_trip = (cost + cost.T) + np.diag(np.full(k, -np.inf))
    base = float(np.max(weights * round_trip.max(axis=1)))
    m = np.minimum(off.min(axis=1), min_return)
    base = max(base, float(weights @ m), triple_bound(cost, weights),
               window_bound(cost, weights, min_return, start=window_start, out=window_out) if windows else 0.0,
               interval_bound(cost, weights, tour_lower) if windows else 0.0)
    t0 = max(tour_lower, float(m.sum()))
    lo, hi = base, max(base, float(weights.max()) * max(tour_upper, t0))
    if not _fits(hi, weights, m, t0):
        return base
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if _fits(mid, weights, m, t0):
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-9 * hi:
            break
    return lo


def _fits(w_max: float, weights: FloatArray, m: FloatArray, t0: float, cap: int = 20000) -> bool:
    """Whether some period ``T ≥ t0`` and counts ``n_i = ceil(w_i T / w_max)`` satisfy ``Σ n_i m_i ≤ T``.

    Errs on "fits" when the check would need more than ``cap`` candidate periods,
    which keeps the bound valid.
    """
    slope = float(weights @ m) / w_max
    if slope >= 1.0:
        return False
    t_big = float(m.sum()) / (1.0 - slope)
    if t_big <= t0:
        return True
    # Σ ceil(.) m_i − T is largest just before a count steps up: check t0 and each step.
    counts = np.ceil((t_big - t0) * weights / w_max) + 1
    if counts.sum() > cap:
        return True
    cands = [t0]
    for wi, ni in zip(weights, counts, strict=True):
        k0 = math.ceil(wi * t0 / w_max)
        cands.extend((k0 + np.arange(int(ni))) * w_max / wi)
    ts = np.asarray([t for t in cands if t0 <= t <= t_big] + [t_big])
    need = (np.ceil(np.outer(ts, weights) / w_max - 1e-12) * m).sum(axis=1)
    return bool(np.any(need <= ts + 1e-9))
