"""The paper's learner as a plain Python loop: the reference for the kernel.

Same algorithm, same xoshiro256** stream and the same floating-point
operations in the same order as the kernel of :func:`mavsurv.planning.learners.kernel.learn_kernel_for`
for the paper's default reading (TD(0), α = C_lr^N_s, ε phases, criteria (4)
and (5) with the ΔV "abs_change" sum, the maximum over the phase), so its
value table is bit-identical to the kernel's.  It exists to check the kernel
and to time a pure-Python loop in ``benchmarks/bench_learner.py``.
"""

from __future__ import annotations

import math

import numpy as np

from mavsurv.planning.learners.params import LearnerParams
from mavsurv.planning.mdp import PatrolMDP

_M64 = (1 << 64) - 1


class _Xoshiro:
    """xoshiro256** on Python ints (same stream as :mod:`.rng`)."""

    def __init__(self, state: np.ndarray) -> None:
        self.s = [int(x) for x in state]

    def next_u64(self) -> int:
        s = self.s
        x = (s[1] * 5) & _M64
        result = ((((x << 7) | (x >> 57)) & _M64) * 9) & _M64
        t = (s[1] << 17) & _M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = ((s[3] << 45) | (s[3] >> 19)) & _M64
        return result

    def uniform(self) -> float:
        return float(self.next_u64() >> 11) * (1.0 / 9007199254740992.0)

    def below(self, n: int) -> int:
        return ((self.next_u64() >> 32) * n) >> 32


def learn_python(mdp: PatrolMDP, params: LearnerParams, rng_state: np.ndarray) -> tuple[list[float], int]:
    """Run the paper's method in pure Python; returns (value table, steps)."""
    if (params.backup, params.alpha, params.phase_criterion, params.dv_mode, params.dv_max_over,
            params.greedy, params.tie_break, params.init) != (
            "td", "power", "dv", "abs_change", "phase", "q", "random", "zero") or not params.std_square:
        raise ValueError("the Python reference implements the paper's default reading only.")
    nxt = mdp.next_state.tolist()
    rew = mdp.reward.tolist()
    dn = mdp.done.tolist()
    n_states, n_a = mdp.next_state.shape
    values = [0.0] * n_states
    c_lr = float(params.c_lr)
    alpha_first = c_lr**params.visits_from
    alpha_now = [alpha_first] * n_states
    rng = _Xoshiro(rng_state)
    gamma, n_u, n_c = float(params.gamma), params.n_u, params.n_c_window
    probs = list(params.greedy_probs)
    s0 = mdp.initial_state
    stamp = [-1] * n_states
    touched: list[tuple[int, float]] = []
    batch = 0
    ring = [0.0] * n_c
    win_n = win_pos = 0
    win_sum = win_sq = phase_max = 0.0
    p = -1 if params.n_random > 0 else 0
    g = 0.0 if p < 0 else probs[0]
    learn = params.learn_random_steps if p < 0 else True
    s, step = s0, 0
    while step < params.max_steps:
        u = rng.next_u64()
        pick = ((u & 0xFFFFFFFF) * n_a) >> 32
        if g >= 1.0:
            greedy = True
        elif g <= 0.0:
            greedy = False
        else:
            greedy = float(u >> 11) * (1.0 / 9007199254740992.0) < g
        if greedy:
            offset = pick
            best, a = -math.inf, 0
            vals_ns = nxt[s]
            for k in range(n_a):
                b = k + offset
                if b >= n_a:
                    b -= n_a
                ns = vals_ns[b]
                q = rew[s][b] + gamma * (values[ns] if ns >= 0 else 0.0)
                if q > best:
                    best, a = q, b
        else:
            a = pick
        ns, d = nxt[s][a], dn[s][a]
        if learn:
            old = values[s]
            target = rew[s][a] + (0.0 if d else gamma * values[ns])
            alpha = alpha_now[s]
            nxt_alpha = alpha * c_lr
            alpha_now[s] = nxt_alpha if nxt_alpha >= 1e-200 else 0.0
            values[s] = old + alpha * (target - old)
            if stamp[s] != batch:
                stamp[s] = batch
                touched.append((s, old))
        step += 1
        s = s0 if d else ns
        done_phase = False
        if step % n_u == 0:
            dv = 0.0
            for idx, old in touched:
                dv += abs(values[idx] - old)
            touched.clear()
            batch += 1
            if p >= 0:
                if win_n == n_c:
                    o = ring[win_pos]
                    win_sum -= o
                    win_sq -= o * o
                else:
                    win_n += 1
                ring[win_pos] = dv
                win_sum += dv
                win_sq += dv * dv
                win_pos = (win_pos + 1) % n_c
                phase_max = max(phase_max, dv)
                if win_n == n_c:
                    mu = win_sum / n_c
                    var = max((win_sq - win_sum * mu) / (n_c - 1), 0.0)
                    if phase_max > 0.0:
                        avg, sd = mu / phase_max * 100.0, math.sqrt(var) / phase_max * 100.0
                    else:
                        avg = sd = 0.0
                    done_phase = avg <= params.c_avg and sd <= params.c_std
        if p < 0 and step >= params.n_random:
            done_phase = True
        if done_phase:
            p += 1
            if p >= len(probs):
                break
            g, learn = probs[p], True
            win_n = win_pos = 0
            win_sum = win_sq = phase_max = 0.0
            if params.reset_visits_each_phase:
                alpha_now = [alpha_first] * n_states
    return values, step
