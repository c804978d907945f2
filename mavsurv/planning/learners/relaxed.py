"""The relaxation bound: an admissible, consistent heuristic for the route learner.

Relax the route MDP to its reward events only.  From a state (cell, visited mask,
timestep ``t``) any episode enters some unvisited targets ``j1, j2, ...`` at
timesteps ``τ1 < τ2 < ...`` and perhaps the destination at ``τe``; its reward is
``Σ (target_reward − p·τi) + (dest_reward · visited − p·τe)``, each term falling
with its timestep.  Every ``τ`` is at least the breadth-first king-move distance
(over the MDP's own legal moves: no-fly cells and their corners avoided) summed
along the sequence, so the best sequence flown at those earliest timesteps, within
the horizon, is an upper bound of the optimal value (stopping early, i.e. reward 0,
is one of the sequences).  What the relaxation ignores: paths pass through the
destination without ending, and through unvisited targets without collecting them.

``F[k, M, τ]`` is the best relaxed reward after collecting target ``k`` at
timestep ``τ`` with mask ``M``, by backward induction over ``τ`` (``n_targets ×
2**n_targets × (horizon + 1)`` entries: 0.3 M at 8 targets and horizon 150); the
bound of any state is then one max over its next event (:func:`state_bound`),
computed when the learner first looks at the state, so nothing is stored per state.

The bound is consistent: a move changes no distance by more than one, so
``h(s) >= r(s, a) + h(s'(a))`` for every action, and Bellman backups from it only
lower values.  ``tests/planning/test_rtdp.py`` checks ``h >= V*`` on every state of
random maps against the exact DP.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

from mavsurv.planning.mdp import PatrolMDP

#: Distance of an unreachable cell (beyond any horizon the size limit allows).
UNREACHABLE = 1 << 40


@njit(cache=True, nogil=True)
def _bfs(move, source, dist_out):
    """King-move distances from ``source`` over the legal-move table (moves are symmetric)."""
    n = move.shape[0]
    for i in range(n):
        dist_out[i] = UNREACHABLE
    queue = np.empty(n, dtype=np.int64)
    dist_out[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail:
        c = queue[head]
        head += 1
        for a in range(8):
            d = move[c, a]
            if d >= 0 and dist_out[d] == UNREACHABLE:
                dist_out[d] = dist_out[c] + 1
                queue[tail] = d
                tail += 1


@njit(cache=True, nogil=True)
def _after_target(dist, target_cells, popcount, horizon, r_target, r_dest, pen, f_out):
    n_t = target_cells.shape[0]
    n_masks = 1 << n_t
    for tau in range(horizon, -1, -1):
        for m in range(n_masks):
            for k in range(n_t):
                if (m >> k) & 1 == 0:
                    continue
                ck = target_cells[k]
                best = 0.0
                d = max(dist[n_t, ck], 1)
                if tau + d <= horizon:
                    best = max(best, r_dest * popcount[m] - (tau + d) * pen)
                for j in range(n_t):
                    if (m >> j) & 1:
                        continue
                    d = max(dist[j, ck], 1)
                    if tau + d <= horizon:
                        best = max(best, r_target - (tau + d) * pen + f_out[j, m | (1 << j), tau + d])
                f_out[k, m, tau] = best


@njit(cache=True, nogil=True)
def state_bound(dist, after, popcount, horizon, r_target, r_dest, pen, pos, mask, t):
    """The relaxation bound of the state (``pos``, ``mask``, ``t``)."""
    n_t = dist.shape[0] - 1
    rem = horizon - t
    best = 0.0
    d = max(dist[n_t, pos], 1)
    if d <= rem:
        best = max(best, r_dest * popcount[mask] - (t + d) * pen)
    for k in range(n_t):
        if (mask >> k) & 1:
            continue
        d = max(dist[k, pos], 1)
        if d <= rem:
            best = max(best, r_target - (t + d) * pen + after[k, mask | (1 << k), t + d])
    return best


@njit(cache=True, nogil=True)
def _all_bounds(dist, after, popcount, horizon, r_target, r_dest, pen, n_cells, n_masks, out):
    for t in range(horizon):
        for m in range(n_masks):
            base = (t * n_masks + m) * n_cells
            for pos in range(n_cells):
                out[base + pos] = state_bound(dist, after, popcount, horizon, r_target, r_dest, pen, pos, m, t)


def relaxation_tables(mdp: PatrolMDP) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """``(dist, after)``: distances from each target and the destination (rows ``0..n_targets``,
    the destination last) to every cell, and ``F[k, M, τ]``.
    """
    smap = mdp.survey_map
    g = smap.grid
    sources = [g.index(c) for c in smap.target_cells] + [mdp.end_index]
    dist = np.empty((len(sources), mdp.n_cells), dtype=np.int64)
    for i, src in enumerate(sources):
        _bfs(mdp.move, src, dist[i])
    n_t = smap.n_targets
    after = np.zeros((max(n_t, 1), mdp.n_masks, mdp.horizon + 1), dtype=np.float64)
    cells = np.asarray(sources[:n_t], dtype=np.int64)
    rp = mdp.rewards
    _after_target(dist, cells, mdp.popcount, mdp.horizon, rp.target_reward, rp.destination_reward_per_target,
                  rp.penalty_per_action, after)
    return dist, after


def relaxed_bound(mdp: PatrolMDP) -> npt.NDArray[np.float64]:
    """The bound of every state (``n_states`` entries; for tests and small maps)."""
    dist, after = relaxation_tables(mdp)
    rp = mdp.rewards
    out = np.empty(mdp.n_states, dtype=np.float64)
    _all_bounds(dist, after, mdp.popcount, mdp.horizon, rp.target_reward, rp.destination_reward_per_target,
                rp.penalty_per_action, mdp.n_cells, mdp.n_masks, out)
    return out
