"""Transitions of the route MDP computed on the fly, in numba (shared by the learning
kernel and the exact solver's kernel).

A state is carried as its parts (cell index, visited mask, timestep), so no
division is needed; the floating-point operations are those of
:meth:`mavsurv.planning.mdp.PatrolMDP.block`, in the same order.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True, inline="always")
def successor(move, target_bit, popcount, model_i, model_f, pos, mask, t, a):
    """Action ``a`` from the state (``pos``, ``mask``, ``t``): ``(next state, reward, next pos, next mask)``.

    The next state is ``n_states`` (the terminal sentinel) where the episode ends.
    The same floating-point operations, in the same order, as
    :meth:`mavsurv.planning.mdp.PatrolMDP.block`, so learned values are
    bit-identical to learning on the dense arrays; nothing per state is stored,
    and the state's parts are carried along, so no division is needed.
    """
    n_cells = model_i[0]
    n_t = model_i[1]
    t1 = t + 1
    dest = move[pos, a]
    if dest < 0:
        if model_i[4] == 0:  # invalid_move "end"
            return model_i[5], 0.0, pos, mask
        dest = pos
    pen = t1 * model_f[2]
    bit = target_bit[dest]
    mask2 = mask | bit
    r = model_f[0] - pen if bit != 0 and (mask & bit) == 0 else 0.0
    at_end = dest == model_i[3]
    r = r + (model_f[1] * popcount[mask2] - pen if at_end else 0.0)
    if at_end or t1 >= model_i[2]:
        return model_i[5], r, dest, mask2
    return ((t1 << n_t) + mask2) * n_cells + dest, r, dest, mask2


@njit(cache=True, nogil=True, inline="always")
def successors(move, target_bit, popcount, model_i, model_f, pos, mask, t, ns8, r8):
    """All 8 successors of (``pos``, ``mask``, ``t``) into row 0 of ``ns8`` and their rewards into ``r8``."""
    for a in range(8):
        ns, r, _p, _m = successor(move, target_bit, popcount, model_i, model_f, pos, mask, t, a)
        ns8[0, a] = ns
        r8[0, a] = r
