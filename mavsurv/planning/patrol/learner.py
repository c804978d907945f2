"""The RL planner for ``tour``: a semi-MDP over targets learned by trial-based value backups.

Formulation (``docs/patrol.md``):

* **State** ``(i, S)``: the drone is at target ``i`` having visited the set ``S``
  (a bit mask) since the loop began at target 0.
* **Action / option** ``j ∉ S``: "fly the shortest legal path to target ``j``";
  its cost is the path length ``cost[i, j]`` (``scipy.sparse.csgraph``).  With
  ``S`` complete the only option is the flight back to target 0.
* **Values** ``V(i, S)`` (cost still to fly) are stored in a dict *only for states
  a trial visited*; an unvisited state reads an admissible estimate ``h``: every
  target still to visit has two legs of the loop at it, each at least as long as
  its cheapest legs, so ``h = ½ Σ_{u ∉ S} (n1_u + n2_u) + ½ (n1_i + n1_0)``
  (``n1``, ``n2``: a target's two cheapest legs) — updated in O(1) per option.
* **Learning**: trials from ``(0, {0})``, ε-greedy on ``Q(s, j) = cost[i, j] +
  V(s')`` (seeded ``numpy.random.Generator``), then Bellman-optimality backups
  ``V(s) ← min_j Q(s, j)`` along the trial, last state first (RTDP, Barto,
  Bradtke & Singh 1995).  Backed-up values stay admissible, so ``V(0, {0})`` is
  a lower bound on the optimum at every moment, and a greedy trial that meets it
  is optimal: the learner then stops ("converged").

Nothing grows like ``cells × 2^targets``: the dict holds the visited states only
(at most one per trial step).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mavsurv.planning.patrol.polish import polish

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class TourLearnerParams:
    """Knobs of the tour learner (defaults measured in ``docs/patrol.md``).

    Budgets are counts, so the same seed gives the same tour on any machine; the
    time limits are only safety caps (a run they cut short depends on the machine).

    Args:
        epsilon: probability of a random option at a step (exploration).
        max_trials: trial budget; None = ``430000 / K²`` clipped to [50, 20000]
            (a trial costs ``O(K²)``: about 3 s on the reference machine).
        time_limit_s: safety cap on the learning's wall-clock time.
        polish_top: how many of the best distinct learned tours are polished by
            2-opt/Or-opt, best first (0 = report the learned tour as is); None =
            32 up to 50 targets, ``1600 / K`` above.
        polish_time_s: safety cap on the polishing (the best tour is always polished).
    """

    epsilon: float = 0.05
    max_trials: int | None = None
    time_limit_s: float = 60.0
    polish_top: int | None = None
    polish_time_s: float = 60.0

    def trials_for(self, k: int) -> int:
        """The trial budget for ``k`` targets."""
        return self.max_trials if self.max_trials is not None else max(50, min(20000, 430000 // (k * k)))

    def polish_for(self, k: int) -> int:
        """How many learned tours to polish for ``k`` targets."""
        return self.polish_top if self.polish_top is not None else (32 if k <= 50 else max(2, 1600 // k))

    def __post_init__(self) -> None:
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon={self.epsilon} not understood.")
        if self.max_trials is not None and self.max_trials < 1:
            raise ValueError(f"max_trials={self.max_trials} not understood.")
        if not (math.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise ValueError(f"time_limit_s={self.time_limit_s} not understood.")
        if self.polish_top is not None and self.polish_top < 0:
            raise ValueError(f"polish_top={self.polish_top} not understood.")


@dataclass(frozen=True, slots=True, kw_only=True)
class TourLearnResult:
    """What the tour learner reached.

    Args:
        order: the tour (target indices from 0, cyclic), polished when asked.
        length: its cost.
        learned_length: the best tour of the trials themselves, before polishing.
        lower_bound: ``V(0, {0})`` after learning (admissible: a lower bound).
        trials: trials run.
        states: values stored (states visited).
        converged: a greedy trial met the lower bound (the tour is optimal).
    """

    order: tuple[int, ...]
    length: float
    learned_length: float
    lower_bound: float
    trials: int
    states: int
    converged: bool


def learn_tour(cost: FloatArray, seed: int = 0, params: TourLearnerParams | None = None) -> TourLearnResult:
    """Learn a short tour of the ``K × K`` leg costs ``cost`` (see the module text)."""
    p = params or TourLearnerParams()
    k = cost.shape[0]
    if cost.shape != (k, k) or k < 2:
        raise ValueError(f"cost matrix of shape {cost.shape} not understood.")
    rng = np.random.default_rng(seed)
    off = cost + np.diag(np.full(k, np.inf))
    two = np.sort(off, axis=1)[:, :2] if k > 2 else np.repeat(off.min(axis=1, keepdims=True), 2, axis=1)
    n1 = two[:, 0]
    half = 0.5 * (two[:, 0] + two[:, 1])
    full = (1 << k) - 1
    values: dict[int, float] = {}
    tours: dict[tuple[int, ...], float] = {}
    best_len: float = math.inf
    best_tour: tuple[int, ...] = (0,)
    bound = 0.0
    deadline = time.perf_counter() + p.time_limit_s
    trials = 0
    converged = False

    def q_values(cur: int, mask: int, rest_half: float, unv: npt.NDArray[np.int64]) -> FloatArray:
        """Q(s, j) for every unvisited j: leg cost + stored value or admissible estimate."""
        after = rest_half - half[unv]
        if len(unv) == 1:
            est = cost[unv, 0]
        elif len(unv) == 2:
            est = cost[unv, unv[::-1]] + cost[unv[::-1], 0]
        else:
            est = after + 0.5 * (n1[unv] + n1[0])
        q = cost[cur, unv] + est
        for n, j in enumerate(unv.tolist()):
            v = values.get(((mask | (1 << j)) << 8) | j)
            if v is not None:
                q[n] = cost[cur, j] + v
        return np.asarray(q, dtype=np.float64)

    max_trials = p.trials_for(k)
    while trials < max_trials and time.perf_counter() < deadline:
        trials += 1
        cur, mask, rest_half = 0, 1, float(half[1:].sum())
        path: list[tuple[int, int, float]] = []
        order = [0]
        length = 0.0
        while mask != full:
            unv = np.flatnonzero(~np.array([(mask >> b) & 1 for b in range(k)], dtype=bool))
            q = q_values(cur, mask, rest_half, unv)
            path.append((cur, mask, rest_half))
            if rng.random() < p.epsilon:
                n = int(rng.integers(len(unv)))
            else:
                ties = np.flatnonzero(q <= q.min() + 1e-12)
                n = int(ties[rng.integers(len(ties))]) if len(ties) > 1 else int(ties[0])
            j = int(unv[n])
            length += float(cost[cur, j])
            rest_half -= float(half[j])
            cur, mask = j, mask | (1 << j)
            order.append(j)
        length += float(cost[cur, 0])
        for cur_s, mask_s, rh in reversed(path):  # backups, last state first
            unv = np.flatnonzero(~np.array([(mask_s >> b) & 1 for b in range(k)], dtype=bool))
            values[(mask_s << 8) | cur_s] = float(q_values(cur_s, mask_s, rh, unv).min())
        tour = tuple(order)
        tours[tour] = length
        if length < best_len:
            best_len, best_tour = length, tour
        bound = values[(1 << 8) | 0]
        if bound >= best_len - 1e-9 * max(1.0, best_len):
            converged = True
            break
    learned = best_len
    final, final_len = list(best_tour), best_len
    top = p.polish_for(k)
    if top and not converged:
        polish_end = time.perf_counter() + p.polish_time_s
        for n, tour in enumerate(sorted(tours, key=tours.__getitem__)[:top]):
            if n and time.perf_counter() > polish_end:
                break
            cand = polish(tour, cost)
            cl = float(sum(cost[cand[i], cand[(i + 1) % k]] for i in range(k)))
            if cl < final_len - 1e-12:
                final, final_len = cand, cl
    return TourLearnResult(order=tuple(final), length=final_len, learned_length=learned,
                           lower_bound=bound, trials=trials, states=len(values),
                           converged=converged)
