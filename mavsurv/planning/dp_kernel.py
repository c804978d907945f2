"""Backward induction of the route MDP in numba, over computed transitions.

The same successors as the learners (:func:`~mavsurv.planning.transitions.successor`)
and the same floating-point operations as the vectorised
:func:`mavsurv.planning.mdp.solve_exact_blocks` reference (``max_a r + γ V(s')``), so the
values are identical; no ``(n_states, 8)`` table is built, so 10 M states take
80 MB and about a second.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from mavsurv.planning.transitions import successor


@njit(cache=True, nogil=True)
def _backward(move, target_bit, popcount, model_i, model_f, gamma, values):
    n_cells = model_i[0]
    n_t = model_i[1]
    horizon = model_i[2]
    n_term = model_i[5]
    n_masks = 1 << n_t
    for t in range(horizon - 1, -1, -1):
        for mask in range(n_masks):
            base = (t * n_masks + mask) * n_cells
            for pos in range(n_cells):
                best = -np.inf
                for a in range(8):
                    ns, r, _p, _m = successor(move, target_bit, popcount, model_i, model_f, pos, mask, t, a)
                    q = r + gamma * (0.0 if ns == n_term else values[ns])
                    best = max(best, q)
                values[base + pos] = best


def backward_call(
    move: npt.NDArray[np.int64], target_bit: npt.NDArray[np.int64], popcount: npt.NDArray[np.float64],
    model: tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]], gamma: float,
) -> tuple[Any, tuple[Any, ...]]:
    """The kernel and its arguments (the last one, the value table, is filled in place)."""
    model_i, model_f = model
    values = np.zeros(int(model_i[5]), dtype=np.float64)
    return _backward, (move, target_bit, popcount, model_i, model_f, float(gamma), values)


def backward_values(
    move: npt.NDArray[np.int64], target_bit: npt.NDArray[np.int64], popcount: npt.NDArray[np.float64],
    model: tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]], gamma: float,
) -> npt.NDArray[np.float64]:
    """Optimal values of every state (length ``n_states``)."""
    kernel, args = backward_call(move, target_bit, popcount, model, gamma)
    kernel(*args)
    values: npt.NDArray[np.float64] = args[-1]
    return values
