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

import threading
import weakref

import numpy as np
import numpy.typing as npt
from numba import njit

from mavsurv.planning.mdp import PatrolMDP
from mavsurv.survey.grid import king_distance_grid

#: Distance of an unreachable cell (beyond any horizon the size limit allows).
UNREACHABLE = 1 << 40


@njit(cache=True, nogil=True)
def state_bound(dist, after, popcount, horizon, r_target, r_dest, pen, pos, mask, t):
    """The relaxation bound of the state (``pos``, ``mask``, ``t``).

    ``max(a, b)`` is written out as numba computes it (``b if b > a else a``): the
    builtin would compile two more implementations on a cold cache.
    """
    n_t = dist.shape[0] - 1
    rem = horizon - t
    best = 0.0
    d = dist[n_t, pos]
    d = 1 if d < 1 else d
    if d <= rem:
        v = r_dest * popcount[mask] - (t + d) * pen
        best = v if v > best else best
    for k in range(n_t):
        if (mask >> k) & 1:
            continue
        d = dist[k, pos]
        d = 1 if d < 1 else d
        if d <= rem:
            v = r_target - (t + d) * pen + after[k, mask | (1 << k), t + d]
            best = v if v > best else best
    return best


@njit(cache=True, nogil=True)
def _all_bounds(dist, after, popcount, horizon, r_target, r_dest, pen, n_cells, n_masks, out):
    for t in range(horizon):
        for m in range(n_masks):
            base = (t * n_masks + m) * n_cells
            for pos in range(n_cells):
                out[base + pos] = state_bound(dist, after, popcount, horizon, r_target, r_dest, pen, pos, m, t)


_TABLES: weakref.WeakKeyDictionary[PatrolMDP, tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]] = \
    weakref.WeakKeyDictionary()
_TABLES_LOCK = threading.Lock()


def relaxation_tables(mdp: PatrolMDP) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """:func:`build_relaxation_tables` once per MDP (read-only arrays): ``reproduce`` runs 500
    trials on one MDP, and building the tables took ~9 ms against ~0.1 ms for a trial's backups.
    """
    with _TABLES_LOCK:
        tables = _TABLES.get(mdp)
        if tables is None:
            tables = build_relaxation_tables(mdp)
            for a in tables:
                a.flags.writeable = False
            _TABLES[mdp] = tables
        return tables


def build_relaxation_tables(mdp: PatrolMDP) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """``(dist, after)``: distances from each target and the destination (rows ``0..n_targets``,
    the destination last) to every cell, and ``F[k, M, τ]``.

    Plain numpy (breadth-first search level by level, :func:`~mavsurv.survey.grid.king_distance_grid`,
    and ``F`` vectorised over targets and masks): no numba function to load before learning.
    """
    smap = mdp.survey_map
    g = smap.grid
    sources = [*smap.target_cells, smap.end]
    dist = np.empty((len(sources), mdp.n_cells), dtype=np.int64)
    for i, cell in enumerate(sources):
        d = king_distance_grid(g, cell, smap.no_fly).reshape(-1).astype(np.int64)
        dist[i] = np.where(d < 0, UNREACHABLE, d)
    n_t, n_masks, horizon = smap.n_targets, mdp.n_masks, mdp.horizon
    rp = mdp.rewards
    after = np.zeros((max(n_t, 1), n_masks, horizon + 1), dtype=np.float64)
    if n_t == 0:
        return dist, after
    cells = [g.index(c) for c in smap.target_cells]
    d_kj = np.maximum(dist[:n_t][:, cells].T, 1)  # [k, j]: from target k to target j
    d_ke = np.maximum(dist[n_t][cells], 1)  # [k]: from target k to the destination
    masks = np.arange(n_masks)
    dest_gain = rp.destination_reward_per_target * mdp.popcount  # [M]
    for tau in range(horizon, -1, -1):
        te = tau + d_ke
        best = np.where((te <= horizon)[:, None], dest_gain[None, :] - (te * rp.penalty_per_action)[:, None], 0.0)
        best = np.maximum(best, 0.0)  # [k, M]
        for j in range(n_t):
            tj = tau + d_kj[:, j]  # [k]
            ok = tj <= horizon
            if not ok.any():
                continue
            m2 = masks | (1 << j)
            cont = after[j][m2[None, :], np.minimum(tj, horizon)[:, None]]  # [k, M]
            gain = rp.target_reward - (tj * rp.penalty_per_action)[:, None] + cont
            open_j = ((masks >> j) & 1) == 0
            best = np.where(ok[:, None] & open_j[None, :], np.maximum(best, gain), best)
        after[:, :, tau] = best
    return dist, after


def relaxed_bound(mdp: PatrolMDP) -> npt.NDArray[np.float64]:
    """The bound of every state (``n_states`` entries; for tests and small maps)."""
    dist, after = relaxation_tables(mdp)
    rp = mdp.rewards
    out = np.empty(mdp.n_states, dtype=np.float64)
    _all_bounds(dist, after, mdp.popcount, mdp.horizon, rp.target_reward, rp.destination_reward_per_target,
                rp.penalty_per_action, mdp.n_cells, mdp.n_masks, out)
    return out
