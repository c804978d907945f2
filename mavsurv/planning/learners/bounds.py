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


def initial_values(mdp: PatrolMDP, kind: str, *, extra: int = 0) -> npt.NDArray[np.float64]:
    """The initial value table of ``kind`` ("zero", "bound" or "constant"), with ``extra``
    zero entries appended (the learners' terminal sentinel) without a second copy.
    """
    out = np.zeros(mdp.n_states + extra, dtype=np.float64)
    if kind == "zero":
        return out
    if kind == "constant":
        rp, n_t = mdp.rewards, mdp.survey_map.n_targets
        out[: mdp.n_states] = max(rp.target_reward, 0.0) * n_t + max(rp.destination_reward_per_target, 0.0) * n_t
        return out
    if kind == "bound":
        upper_bound(mdp, out=out[: mdp.n_states])
        return out
    raise ValueError(f"init={kind!r} not understood.")


def upper_bound(mdp: PatrolMDP, out: npt.NDArray[np.float64] | None = None) -> npt.NDArray[np.float64]:
    """Admissible bound: each still-reachable target at its earliest arrival, plus
    the destination at its earliest arrival carrying every reachable target.

    Valid for any γ <= 1 because each term is clamped at 0 (discounting only
    shrinks positive rewards) and each reward is earned at most once.  Computed
    one timestep at a time into ``out`` (allocated if None), so the temporaries
    stay at ``n_cells x 2**targets`` entries.
    """
    m = mdp.survey_map
    g = m.grid
    rp = mdp.rewards
    n_cells, n_masks, horizon = mdp.n_cells, mdp.n_masks, mdp.horizon
    if out is None:
        out = np.empty(mdp.n_states, dtype=np.float64)
    rows = np.arange(n_cells) // g.cols
    cols = np.arange(n_cells) % g.cols

    def cheb(cell: tuple[int, int]) -> npt.NDArray[np.int64]:
        # at least 1: from the cell itself (a state no episode reaches, but the
        # table covers it) the drone must move off and back, or hold with "stay"
        return np.maximum(np.maximum(np.abs(rows - cell[0]), np.abs(cols - cell[1])), 1)

    masks = np.arange(n_masks)[:, None]  # (mask, pos)
    popcount = np.array([bin(k).count("1") for k in range(n_masks)], dtype=np.float64)[:, None]
    d_targets = [cheb(cell)[None, :] for cell in m.target_cells]
    open_ = [((masks >> j) & 1) == 0 for j in range(len(d_targets))]
    d_end = cheb(m.end)[None, :]
    block = n_cells * n_masks
    for t in range(horizon):
        remaining = horizon - t
        total = np.zeros((n_masks, n_cells), dtype=np.float64)
        n_reach = np.zeros((n_masks, n_cells), dtype=np.float64)
        for d, op in zip(d_targets, open_, strict=True):
            ok = op & (d <= remaining)
            gain = np.maximum(rp.target_reward - rp.penalty_per_action * (t + d), 0.0)
            total += np.where(ok, gain, 0.0)
            n_reach += ok
        dest = rp.destination_reward_per_target * (popcount + n_reach) - rp.penalty_per_action * (t + d_end)
        total += np.where(d_end <= remaining, np.maximum(dest, 0.0), 0.0)
        out[t * block:(t + 1) * block] = total.reshape(-1)
    return out
