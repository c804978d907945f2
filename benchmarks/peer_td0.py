"""An independent, plain numba implementation of the paper's learner: the speed peer.

Written from Lee & Cha (2020), Sec. III (and Junell et al.'s schedule for the
baseline), not from ``mavsurv/planning/learners/kernel.py``: the way one would
write TD(0) in numba without tuning it.  ``benchmarks/bench_learner.py`` times it
against mavsurv's kernel on the same map, in the same process, one thread.

What it does, per step: pick the greedy action with probability ε (the paper's
meaning of ε; ties broken at random) else a random one, read the dense model
tables (``PatrolMDP.next_state`` / ``reward`` / ``done``, the same environment the
kernel reads), apply ``V(s) += α [r + γ V(s') − V(s)]`` with α = C_lr^N_s (paper,
``pow`` per step) or 1/N_s (scheduled), N_s reset at each phase.  The paper's
phases end by criteria (4) and (5) on ΔV, "the summed difference of all values"
over N_u steps (the states touched in those steps, their change over the batch),
over a window of N_c / N_u values, divided by the largest ΔV of the phase; the
scheduled phases have fixed lengths.  Randomness is numba's ``np.random``
(seeded per trial), so its trajectories are not the kernel's; the benchmark
checks that its rewards and step counts agree with the kernel's in distribution.

Plain means: branches where the algorithm has them, ``pow`` for α, an
``np.argmax``-style scan, window statistics recomputed per batch.  It is not
made slow on purpose: the model tables are the same, it allocates nothing in
the loop and ΔV costs O(N_u), not O(n_states).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _greedy(next_state, reward, done, values, s, gamma):
    """argmax_a r(s, a) + γ V(s'), ties at random."""
    best = -np.inf
    n_best = 0
    choice = 0
    for a in range(8):
        q = reward[s, a]
        if not done[s, a]:
            q += gamma * values[next_state[s, a]]
        if q > best:
            best = q
            choice = a
            n_best = 1
        elif q == best:
            n_best += 1
            if np.random.randint(n_best) == 0:  # reservoir pick among the tied actions
                choice = a
    return choice


@njit(cache=True)
def td0(next_state, reward, done, s0, seed, paper, greedy_probs, phase_steps, n_random,
        c_lr, gamma, n_u, n_window, c_avg, c_std, max_steps):
    """One trial; returns (steps, values).  ``paper``: α = C_lr^N, ΔV criteria; else α = 1/N, fixed phases."""
    np.random.seed(seed)
    n_states = next_state.shape[0]
    values = np.zeros(n_states)
    visits = np.zeros(n_states, dtype=np.int64)
    last_batch = np.full(n_states, -1, dtype=np.int64)
    touched = np.zeros(n_u, dtype=np.int64)
    before = np.zeros(n_u)
    window = np.zeros(n_window)
    s = s0
    step = 0
    batch = 0
    n_touched = 0
    phase = -1  # the N_R random steps first
    eps = 0.0
    phase_len = 0
    n_dv = 0
    dv_max = 0.0
    while step < max_steps:
        if np.random.random() < eps:
            a = _greedy(next_state, reward, done, values, s, gamma)
        else:
            a = np.random.randint(8)
        r = reward[s, a]
        end = done[s, a]
        nxt = next_state[s, a]
        target = r if end else r + gamma * values[nxt]
        if last_batch[s] != batch:
            last_batch[s] = batch
            touched[n_touched] = s
            before[n_touched] = values[s]
            n_touched += 1
        if paper:
            alpha = c_lr ** visits[s]
        else:
            alpha = 1.0 / (visits[s] + 1)
        visits[s] += 1
        values[s] += alpha * (target - values[s])
        s = s0 if end else nxt
        step += 1
        phase_len += 1
        next_phase = False
        if step % n_u == 0:
            dv = 0.0
            for k in range(n_touched):
                dv += abs(values[touched[k]] - before[k])
            n_touched = 0
            batch += 1
            if phase >= 0 and paper:
                window[n_dv % n_window] = dv
                n_dv += 1
                dv_max = max(dv_max, dv)
                if n_dv >= n_window:
                    if dv_max == 0.0:  # nothing changes any more: converged
                        next_phase = True
                    else:
                        mean = window.sum() / n_window
                        var = 0.0
                        for k in range(n_window):
                            var += (window[k] - mean) ** 2
                        std = math.sqrt(var / (n_window - 1))
                        next_phase = mean / dv_max * 100.0 <= c_avg and std / dv_max * 100.0 <= c_std
        if phase < 0:
            next_phase = step >= n_random
        elif not paper:
            next_phase = phase_len >= phase_steps[phase]
        if next_phase:
            phase += 1
            if phase == greedy_probs.shape[0]:
                break
            eps = greedy_probs[phase]
            phase_len = 0
            n_dv = 0
            dv_max = 0.0
            visits[:] = 0
    return step, values
