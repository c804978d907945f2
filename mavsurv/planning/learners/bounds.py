"""Initial value tables: zeros, or admissible (optimistic) upper bounds.

An upper bound ``U(s) >= V*(s)`` lets greedy trials with Bellman-optimality
backups explore by optimism alone: a state's value only falls once it has been
tried, and a greedy trial that changes no value has provably found an optimal
route (the RTDP / LRTA* argument for deterministic acyclic problems).

The "bound" table uses only what the agent can see on its map without any
search: king (Chebyshev) distances, which never exceed the flown distance
(no-fly cells only make paths longer), and the reward constants.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mavsurv.planning.mdp import PatrolMDP


def initial_values(mdp: PatrolMDP, kind: str) -> npt.NDArray[np.float64]:
    """The initial value table of ``kind`` ("zero", "bound" or "constant")."""
    if kind == "zero":
        return np.zeros(mdp.n_states, dtype=np.float64)
    if kind == "constant":
        rp, n_t = mdp.rewards, mdp.survey_map.n_targets
        c = max(rp.target_reward, 0.0) * n_t + max(rp.destination_reward_per_target, 0.0) * n_t
        return np.full(mdp.n_states, c, dtype=np.float64)
    if kind == "bound":
        return upper_bound(mdp)
    raise ValueError(f"init={kind!r} not understood.")


def upper_bound(mdp: PatrolMDP) -> npt.NDArray[np.float64]:
    """Admissible bound: each still-reachable target at its earliest arrival, plus
    the destination at its earliest arrival carrying every reachable target.

    Valid for any γ <= 1 because each term is clamped at 0 (discounting only
    shrinks positive rewards) and each reward is earned at most once.
    """
    m = mdp.survey_map
    g = m.grid
    rp = mdp.rewards
    n_cells, n_masks, horizon = mdp.n_cells, mdp.n_masks, mdp.horizon
    rows = np.arange(n_cells) // g.cols
    cols = np.arange(n_cells) % g.cols

    def cheb(cell: tuple[int, int]) -> npt.NDArray[np.int64]:
        # at least 1: from the cell itself (a state no episode reaches, but the
        # table covers it) the drone must move off and back, or hold with "stay"
        return np.maximum(np.maximum(np.abs(rows - cell[0]), np.abs(cols - cell[1])), 1)

    t = np.arange(horizon)[:, None, None]  # (t, mask, pos)
    remaining = horizon - t
    masks = np.arange(n_masks)[None, :, None]
    total = np.zeros((horizon, n_masks, n_cells), dtype=np.float64)
    n_reach = np.zeros((horizon, n_masks, n_cells), dtype=np.float64)
    for j, cell in enumerate(m.target_cells):
        d = cheb(cell)[None, None, :]
        open_ = ((masks >> j) & 1) == 0
        ok = open_ & (d <= remaining)
        gain = np.maximum(rp.target_reward - rp.penalty_per_action * (t + d), 0.0)
        total += np.where(ok, gain, 0.0)
        n_reach += ok
    popcount = np.array([bin(k).count("1") for k in range(n_masks)], dtype=np.float64)[None, :, None]
    d_end = cheb(m.end)[None, None, :]
    dest = rp.destination_reward_per_target * (popcount + n_reach) - rp.penalty_per_action * (t + d_end)
    total += np.where(d_end <= remaining, np.maximum(dest, 0.0), 0.0)
    return total.reshape(-1).astype(np.float64)
