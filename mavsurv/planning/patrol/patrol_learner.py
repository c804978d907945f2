"""The RL planner for ``patrol``: trial-based value backups over visit-sequence prefixes.

Formulation (``docs/patrol.md``):

* **State**: the prefix of the visit sequence flown so far (:class:`.prefix.Prefix`):
  the patrol objective, a *maximum* of weighted revisit intervals, depends on
  when each target was last passed, so the prefix is the Markov state.
* **Actions / options**: "fly the fastest legal path to target ``j``" (any
  ``j`` but the current one: a heavy target may come back) and, once every
  target has been passed, "close the loop" back to ``s_0``.
* **Value** ``V(prefix)``: the best objective reachable below it.  Stored in a
  dict only for prefixes a trial visited; any other reads the admissible bound
  :meth:`.prefix.PatrolModel.bound`.
* **Learning**: ε-greedy trials from ``(s_0)`` (seeded ``numpy.random.Generator``)
  that end by closing the loop, then backups ``V(s) ← min_a Q(s, a)`` along the
  trial, last state first (RTDP on a min-max objective).  ``V(root)`` stays a
  lower bound; a greedy trial that meets it is optimal (within ``max_passes``)
  and the learner stops.

Beyond :data:`TREE_TARGETS` targets the prefix tree is too bushy for trials to
cover: the learner then starts from the learned *tour* (:mod:`.learner`, the
cyclic strategy that is optimal for equal weights) and inserts extra passes of
the target with the worst weighted lag where that lowers the objective
(:func:`insert_passes`, a local search, measured in ``docs/patrol.md``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from mavsurv.planning.patrol.loop import sequence_lags
from mavsurv.planning.patrol.prefix import FloatArray, PatrolModel, Prefix

TREE_TARGETS = 8
"""Largest patrol learned over the prefix tree (larger ones: tour + pass insertion)."""
_CLOSE = -1


@dataclass(frozen=True, slots=True, kw_only=True)
class PatrolLearnResult:
    """What the patrol learner reached.

    Args:
        seq: the best visit sequence (cyclic, from target 0).
        value: its objective (model lags; worst weighted lag, s).
        lower_bound: ``V(root)`` (a lower bound within ``max_passes``).
        trials: trials run.
        states: values stored.
        converged: a greedy trial met ``V(root)``.
    """

    seq: tuple[int, ...]
    value: float
    lower_bound: float
    trials: int
    states: int
    converged: bool


def objective(seq: tuple[int, ...] | list[int], model: PatrolModel) -> float:
    """Worst weighted model lag of a cyclic visit sequence."""
    return float(np.max(model.weights * sequence_lags(seq, model.cost, model.k)))


def learn_patrol(model: PatrolModel, seed: int = 0, *, epsilon: float = 0.1, max_trials: int = 200000,
                 time_limit_s: float = 10.0, incumbent: tuple[int, ...] | None = None) -> PatrolLearnResult:
    """Learn a patrol sequence by RTDP trials over prefixes (see the module text).

    Args:
        model: leg times, weights, bounds.
        seed: seed of the exploration.
        epsilon: probability of a random option at a step.
        max_trials: trial budget.
        time_limit_s: wall-clock budget.
        incumbent: a sequence already known (e.g. the learned tour); its value is the
            starting best.
    """
    rng = np.random.default_rng(seed)
    values: dict[tuple[int, ...], float] = {}
    best_seq = incumbent if incumbent is not None else tuple(range(model.k))
    best = objective(best_seq, model)
    root = model.root()
    deadline = time.perf_counter() + time_limit_s
    trials = 0
    converged = False

    def options(p: Prefix) -> list[tuple[int, float, Prefix | None]]:
        out: list[tuple[int, float, Prefix | None]] = []
        cur = p.seq[-1]
        for j in range(model.k):
            if j == cur:
                continue
            c = model.child(p, j)
            v = values.get(c.seq)
            out.append((j, model.bound(c) if v is None else v, c))
        close = model.close_value(p)
        if math.isfinite(close):
            out.append((_CLOSE, close, None))
        return out

    while trials < max_trials and time.perf_counter() < deadline:
        trials += 1
        p = root
        path = [p]
        value = math.inf
        while True:
            opts = options(p)
            finite = [o for o in opts if math.isfinite(o[1])]
            if not finite:
                break
            if rng.random() < epsilon:
                pick = finite[int(rng.integers(len(finite)))]
            else:
                q = min(o[1] for o in finite)
                ties = [o for o in finite if o[1] <= q + 1e-12]
                pick = ties[int(rng.integers(len(ties)))]
            if pick[0] == _CLOSE:
                value = pick[1]
                break
            assert pick[2] is not None
            p = pick[2]
            path.append(p)
        if value < best - 1e-12:
            best, best_seq = value, p.seq
        for node in reversed(path):  # backups, last state first
            opts = options(node)
            values[node.seq] = min((o[1] for o in opts), default=math.inf)
        if values[root.seq] >= best - 1e-9 * best:
            converged = True
            break
    return PatrolLearnResult(seq=tuple(best_seq), value=best, lower_bound=values.get(root.seq, model.floor),
                             trials=trials, states=len(values), converged=converged)


def insert_passes(seq: tuple[int, ...], model: PatrolModel, rounds: int = 200) -> tuple[int, ...]:
    """Local search: add a pass of the worst target, or drop a pass, wherever that lowers the objective."""
    cur = list(seq)
    val = objective(cur, model)
    for _ in range(rounds):
        lags = model.weights * sequence_lags(cur, model.cost, model.k)
        worst = int(np.argmax(lags))
        cand_best, cand_val = None, val
        for pos in range(1, len(cur) + 1):
            a, b = cur[pos - 1], cur[pos % len(cur)]
            if worst in (a, b):
                continue
            cand = [*cur[:pos], worst, *cur[pos:]]
            v = objective(cand, model)
            if v < cand_val - 1e-9:
                cand_best, cand_val = cand, v
        for pos in range(len(cur)):
            cand = cur[:pos] + cur[pos + 1:]
            if cur.count(cur[pos]) < 2 or any(cand[q] == cand[(q + 1) % len(cand)] for q in range(len(cand))):
                continue
            v = objective(cand, model)
            if v < cand_val - 1e-9:
                cand_best, cand_val = cand, v
        if cand_best is None:
            break
        cur, val = cand_best, cand_val
    k = cur.index(0)
    return tuple(cur[k:] + cur[:k])


def model_for(cost: FloatArray, weights: FloatArray, ret: FloatArray, floor: float, max_passes: int) -> PatrolModel:
    """A :class:`PatrolModel` (checked)."""
    if cost.shape[0] != len(weights) or max_passes < cost.shape[0]:
        raise ValueError("patrol model not understood.")
    return PatrolModel(cost=cost, weights=weights, ret=ret, floor=floor, max_passes=max_passes)
