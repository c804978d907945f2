"""The improved route learner: real-time dynamic programming (RTDP) from the relaxation bound.

Greedy trials from the start state, each state on the way backed up with the
Bellman-optimality rule ``V(s) ← max_a r(s, a) + V(s'(a))`` over the known
deterministic afterstate model (γ = 1, the finite horizon), ties broken at random.
Values start at the admissible relaxation bound (:mod:`.relaxed`), evaluated when a
state is first looked at, so the value table is touched only where trials go:
``values`` and ``known`` are zero-filled arrays mapped page by page (4 KB pages, not
numpy's huge pages: :func:`_sparse_zeros`), so the memory is that of the states
visited, not of the state space.

The stop rule is that of the improved method (``docs/ablation.md``, D): a trial
that changes no value by more than ``residual_tol``.  Values are upper bounds of
the optimum throughout (admissible start, max backups), so at that point the
trial's reward equals ``V(s0) >= V*(s0)``: the route is optimal, and ``V(s0)`` is
its certificate.  Stopped at ``max_steps`` backups instead (``capped``), ``V(s0)``
is still a valid upper bound.

The kernel runs in chunks of about ``chunk`` backups (at trial boundaries), so the
caller can report progress; the chunks give the same result as one call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import int64, njit, uint64

from mavsurv.planning.convergence import LearnHistory
from mavsurv.planning.learners.relaxed import relaxation_tables, state_bound
from mavsurv.planning.learners.rng import next_u64, seed_state
from mavsurv.planning.mdp import PatrolMDP
from mavsurv.planning.transitions import successor

# state[] slots carried between chunks
ST_STEPS, ST_TRIALS, ST_DONE, ST_CAPPED, ST_ROUTE_LEN, ST_HIST = 0, 1, 2, 3, 4, 5
ST_SIZE = 6
LOW32 = np.uint64(0xFFFFFFFF)
#: Trials whose ΔV is recorded for the convergence plot.
MAX_HISTORY = 100_000


@njit(cache=True, nogil=True, inline="always")
def _value(values, known, dist, after, popcount, model_i, model_f, s, pos, mask, t):
    if s == model_i[5]:
        return 0.0
    if known[s]:
        return values[s]
    return state_bound(dist, after, popcount, model_i[2], model_f[0], model_f[1], model_f[2], pos, mask, t)


@njit(cache=True, nogil=True)
def rtdp_chunk(move, target_bit, popcount, model_i, model_f, s0, values, known, dist, after, rng,
               residual_tol, max_steps, stop_at, route, hist_iter, hist_dv, state, ep):
    """Run trials until one is residual-free, ``max_steps`` backups, or ``stop_at`` backups
    (checked between trials); ``state`` carries the counters between calls; ``ep`` (as
    long as ``route``) is scratch.  No allocation and no ``max()`` here: numba compiles
    their implementations too, which was a fifth of the first ``plan``'s compile.
    """
    n_term = model_i[5]
    pos0 = s0 % model_i[0]
    steps = state[ST_STEPS]
    while True:
        if steps >= max_steps:
            state[ST_CAPPED] = 1
            break
        if steps >= stop_at:
            break
        s = s0
        pos = pos0
        mask = int64(0)
        t = int64(0)
        res = 0.0
        dv = 0.0
        n = 0
        while True:
            u = next_u64(rng)
            off = int64(((u & LOW32) * uint64(8)) >> uint64(32))
            best = -np.inf
            a_best = 0
            for k in range(8):
                a = (k + off) & 7
                ns, r, p2, m2 = successor(move, target_bit, popcount, model_i, model_f, pos, mask, t, a)
                q = r + _value(values, known, dist, after, popcount, model_i, model_f, ns, p2, m2, t + 1)
                if q > best:
                    best = q
                    a_best = a
            old = _value(values, known, dist, after, popcount, model_i, model_f, s, pos, mask, t)
            values[s] = best
            known[s] = 1
            diff = abs(best - old)
            dv += diff
            res = diff if diff > res else res  # max(res, diff), as numba's max() computes it
            steps += 1
            ep[n] = a_best
            n += 1
            ns, r, p2, m2 = successor(move, target_bit, popcount, model_i, model_f, pos, mask, t, a_best)
            if ns == n_term:
                break
            s = ns
            pos = p2
            mask = m2
            t += 1
        h = state[ST_HIST]
        if h < hist_iter.shape[0]:
            hist_iter[h] = steps
            hist_dv[h] = dv
            state[ST_HIST] = h + 1
        state[ST_TRIALS] += 1
        if res <= residual_tol:
            state[ST_DONE] = 1
            for k in range(n):
                route[k] = ep[k]
            state[ST_ROUTE_LEN] = n
            break
    state[ST_STEPS] = steps
    return steps


@dataclass(frozen=True, slots=True, kw_only=True)
class RtdpOutcome:
    """What one RTDP run found.

    Attributes:
        steps: backups done (one per state visited in a trial: the "iterations").
        trials: greedy trials run.
        actions: the route: the residual-free trial's actions, else the greedy rollout.
        reward: undiscounted paper reward of the route.
        converged: a trial changed no value (the route is then proven optimal).
        upper_bound: ``V(s0)`` after learning: a valid upper bound of the optimum.
        start_bound: the relaxation bound of the start state, before learning.
        history: per-trial ΔV (sum of value changes), for the convergence plot.
        values: the learned values where trials went, 0 elsewhere (``n_states`` entries).
    """

    steps: int
    trials: int
    actions: tuple[int, ...]
    reward: float
    converged: bool
    upper_bound: float
    start_bound: float
    history: LearnHistory
    values: npt.NDArray[np.float64]


def learn_rtdp(
    mdp: PatrolMDP, seed: int, *, max_steps: int, residual_tol: float = 1e-9, chunk: int = 200_000,
    progress: Callable[[int, int], None] | None = None, record_history: bool = True,
) -> RtdpOutcome:
    """Run RTDP on ``mdp`` with ``seed`` until a residual-free trial or ``max_steps`` backups.

    ``progress(done, max_steps)`` is called after each chunk of about ``chunk`` backups.
    """
    if max_steps < 1 or chunk < 1:
        raise ValueError(f"max_steps={max_steps}, chunk={chunk} not understood.")
    dist, after = relaxation_tables(mdp)
    model_i, model_f = mdp.kernel_model
    values, known = _sparse_zeros(mdp.n_states)
    rng = seed_state(seed)
    route = np.zeros(mdp.horizon, dtype=np.int64)
    ep = np.empty(mdp.horizon, dtype=np.int64)
    n_hist = MAX_HISTORY if record_history else 0
    hist_iter = np.zeros(n_hist, dtype=np.int64)
    hist_dv = np.zeros(n_hist, dtype=np.float64)
    state = np.zeros(ST_SIZE, dtype=np.int64)
    s0 = np.int64(mdp.initial_state)
    pos0 = mdp.initial_state % mdp.n_cells
    rp = mdp.rewards
    start_bound = float(state_bound(dist, after, mdp.popcount, mdp.horizon, rp.target_reward,
                                    rp.destination_reward_per_target, rp.penalty_per_action, pos0, 0, 0))
    if progress is not None:
        progress(0, max_steps)
    while not (state[ST_DONE] or state[ST_CAPPED]):
        stop_at = min(int(state[ST_STEPS]) + chunk, max_steps)
        rtdp_chunk(mdp.move, mdp.target_bit, mdp.popcount, model_i, model_f, s0, values, known, dist, after, rng,
                   float(residual_tol), np.int64(max_steps), np.int64(stop_at), route, hist_iter, hist_dv, state, ep)
        if progress is not None:
            progress(int(state[ST_STEPS]), max_steps)
    converged = bool(state[ST_DONE])
    if converged:
        actions = tuple(int(a) for a in route[: int(state[ST_ROUTE_LEN])])
    else:
        actions = _greedy(mdp, values, known, dist, after)
    upper = float(values[mdp.initial_state]) if known[mdp.initial_state] else start_bound
    n_h = int(state[ST_HIST])
    history = LearnHistory(dv_iterations=hist_iter[:n_h].copy(), dv=hist_dv[:n_h].copy(),
                           avg_pct=np.full(n_h, math.nan), std_pct=np.full(n_h, math.nan),
                           phase_starts=[(0, 1.0)])
    return RtdpOutcome(steps=int(state[ST_STEPS]), trials=int(state[ST_TRIALS]), actions=actions,
                       reward=mdp.evaluate_actions(list(actions)), converged=converged, upper_bound=upper,
                       start_bound=start_bound, history=history, values=values)


def _sparse_zeros(n: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8]]:
    """``values`` and ``known`` as zero-filled arrays whose pages are mapped only where written.

    numpy asks the kernel for transparent huge pages on large arrays
    (``madvise(MADV_HUGEPAGE)``); then each state a trial touches would map 2 MB, and 100
    backups on a 25 M-state map took 250 MB (measured).  With 4 KB pages they take 0.4 MB.
    The setting is numpy's, global, so it is restored at once.
    """
    set_hugepage = getattr(getattr(np, "_core", np).multiarray, "_set_madvise_hugepage", None)
    previous = set_hugepage(False) if set_hugepage is not None else None
    try:
        return np.zeros(n, dtype=np.float64), np.zeros(n, dtype=np.uint8)
    finally:
        if set_hugepage is not None:
            set_hugepage(previous)


def _greedy(mdp: PatrolMDP, values: npt.NDArray[np.float64], known: npt.NDArray[np.uint8],
            dist: npt.NDArray[np.int64], after: npt.NDArray[np.float64]) -> tuple[int, ...]:
    """The greedy route of the learned values (ties to the lowest action), bounds where unlearned."""
    rp = mdp.rewards
    s, actions = mdp.initial_state, []
    for _ in range(mdp.horizon):
        best, a_best = -math.inf, 0
        for a in range(8):
            ns, r, _done = mdp.step(s, a)
            if ns < 0:
                v = 0.0
            elif known[ns]:
                v = float(values[ns])
            else:
                cell, mask, t = mdp.decode(ns)
                v = float(state_bound(dist, after, mdp.popcount, mdp.horizon, rp.target_reward,
                                      rp.destination_reward_per_target, rp.penalty_per_action,
                                      mdp.survey_map.grid.index(cell), mask, t))
            if r + v > best:
                best, a_best = r + v, a
        actions.append(a_best)
        s, _r, done = mdp.step(s, a_best)
        if done:
            break
    return tuple(actions)
