"""The partition learner: policy-gradient (REINFORCE) over "which slot watches target i".

Formulation (``docs/fleet.md``): an episode assigns every target a slot, one decision per
target, from a softmax policy ``π(k | i) ∝ exp θ[i, k]``; its reward is ``-value / v0``,
the fleet's worst weighted lag (relief included, :class:`.plan.FleetEvaluator`) relative to
the starting partition's.  The actions are masked to the slots that already hold one of the
target's nearest neighbours (a target can only move across a border), and ``θ`` starts at
``BETA`` on the starting partition's slot (the best classical partition of the same run).
After each episode, ``θ[i, ·] += lr (r - b) (onehot(a_i) - π(· | i))`` with ``b`` a running
mean of the rewards.  The best partition sampled is kept, then polished by first-improvement
moves of single targets to a neighbouring slot and exchanges of two neighbours (labelled
``+polish`` when that lowers it).

Randomness is a seeded ``numpy.random.Generator``; with ``time_limit_s`` None the learner
runs a fixed number of episodes, so the same seed gives the same partition on any machine.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

Partition = list[list[int]]
EPISODES = 200
"""Episodes without a time limit."""
BETA = 3.0
"""Initial logit of the starting partition's slot."""
NEIGHBOURS = 4
"""A target may move to a slot that holds one of its this many nearest targets."""
LR = 2.0


@dataclass(frozen=True, slots=True, kw_only=True)
class LearnedPartition:
    """What the learner reached: the partition, its value, the label (learner / learner+polish) and figures."""

    parts: Partition
    value: float
    label: str
    stats: dict[str, float] = field(default_factory=dict)


def _parts(assign: np.ndarray, n: int) -> Partition:
    return [[int(i) for i in np.flatnonzero(assign == k)] for k in range(n)]


def _polish(value: Callable[[Partition], float], parts: Partition, v: float, near: np.ndarray,
            deadline: float, rounds: int = 50) -> tuple[Partition, float]:
    """Move single targets to a neighbouring slot, or swap two neighbours, while that lowers the value.

    At most ``rounds`` passes.
    """
    improved = True
    while improved and rounds > 0 and time.perf_counter() < deadline:
        rounds -= 1
        improved = False
        for k in range(len(parts)):
            for i in list(parts[k]):
                if len(parts[k]) < 2:
                    break
                homes = {q for q in range(len(parts)) if q != k and any(j in parts[q] for j in near[i])}
                for q in sorted(homes):
                    cand = [list(p) for p in parts]
                    cand[k].remove(i)
                    cand[q].append(i)
                    cv = value(cand)
                    if cv < v * (1 - 1e-9):
                        parts, v, improved = cand, cv, True
                        break
        if not improved:
            parts, v, improved = _swap(value, parts, v, near)
    return parts, v


def _swap(value: Callable[[Partition], float], parts: Partition, v: float,
          near: np.ndarray) -> tuple[Partition, float, bool]:
    """The first exchange of two neighbouring targets of different slots that lowers the value."""
    slot_of = {i: k for k, p in enumerate(parts) for i in p}
    for i in sorted(slot_of):
        for j in (int(x) for x in near[i]):
            k, q = slot_of[i], slot_of[j]
            if k == q or j < i:
                continue
            cand = [list(p) for p in parts]
            cand[k][cand[k].index(i)] = j
            cand[q][cand[q].index(j)] = i
            cv = value(cand)
            if cv < v * (1 - 1e-9):
                return cand, cv, True
    return parts, v, False


def learn_partition(value: Callable[[Partition], float], start: Partition, *, seed: int,
                    time_limit_s: float | None, cost: np.ndarray) -> LearnedPartition:
    """Learn a partition from ``start`` (module text); ``cost`` is the targets' leg times (for the neighbours)."""
    rng = np.random.default_rng(seed)
    n = len(start)
    k_targets = sum(len(p) for p in start)
    assign0 = np.empty(k_targets, dtype=np.int64)
    for k, p in enumerate(start):
        assign0[p] = k
    near = np.argsort(cost + np.diag(np.full(k_targets, np.inf)), axis=1)[:, :NEIGHBOURS]
    theta = np.full((k_targets, n), -math.inf)
    v0 = value(start)
    best, best_v = [list(p) for p in start], v0
    baseline = -1.0
    deadline = math.inf if time_limit_s is None else time.perf_counter() + time_limit_s
    episodes = 0
    while (episodes < EPISODES if time_limit_s is None else time.perf_counter() < deadline):
        episodes += 1
        # the mask follows the best partition's borders
        best_assign = np.empty(k_targets, dtype=np.int64)
        for k, p in enumerate(best):
            best_assign[p] = k
        allowed = np.zeros((k_targets, n), dtype=bool)
        allowed[np.arange(k_targets), best_assign] = True
        allowed[np.arange(k_targets)[:, None], best_assign[near]] = True
        theta = np.where(allowed, np.where(np.isfinite(theta), theta, 0.0), -math.inf)
        if episodes == 1:
            theta[np.arange(k_targets), assign0] = BETA
        z = theta - theta.max(axis=1, keepdims=True)
        pi = np.exp(z)
        pi /= pi.sum(axis=1, keepdims=True)
        u = rng.random(k_targets)[:, None]
        a = np.minimum((pi.cumsum(axis=1) < u).sum(axis=1), n - 1)
        parts = _parts(a, n)
        v = value(parts)
        r = -v / v0 if math.isfinite(v) else -2.0
        grad = -pi
        grad[np.arange(k_targets), a] += 1.0
        theta = np.where(allowed, theta + LR * (r - baseline) * grad, -math.inf)
        baseline += 0.1 * (r - baseline)
        if v < best_v * (1 - 1e-9):
            best, best_v = parts, v
    learned_v = best_v
    polish_deadline = math.inf if time_limit_s is None else time.perf_counter() + max(1.0, 0.2 * time_limit_s)
    best, best_v = _polish(value, best, best_v, near, polish_deadline)
    label = "learner" + ("+polish" if best_v < learned_v * (1 - 1e-9) else "")
    if best_v >= v0 * (1 - 1e-9):
        label = "learner (no gain)"
    return LearnedPartition(parts=best, value=best_v, label=label,
                            stats={"episodes": episodes, "learned_value_s": learned_v, "start_value_s": v0})
