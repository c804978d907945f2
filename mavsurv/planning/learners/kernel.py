"""The numba learning kernel: one loop for the paper's method, the scheduled
baseline and the improved planner, selected by flags (see :mod:`.params`).

Design notes (why it looks like this):

* The MDP is deterministic and tabular.  Its transitions are computed, not
  stored: :func:`successors` derives the 8 next states and rewards of a state from
  the per-cell move table and target bits (:attr:`mavsurv.planning.mdp.PatrolMDP.kernel_model`),
  so memory is the value table alone (8 bytes a state) and 10 M-state maps fit.
  The kernel keeps the value table, the visit counts and everything it records in
  preallocated arrays.
* Episode ends are a sentinel state ``n_states`` whose value stays 0, so the
  look-ahead ``r + γV(s')`` has no branch; ``values`` has ``n_states + 1`` entries.
* ΔV is computed per N_u batch from the states touched in that batch only
  (their value at first touch is saved), so it costs O(N_u), never O(n_states).
* Criteria (4) and (5) use running sums over a ring buffer of the last N_c
  ΔV values, so checking them costs O(1) per batch.
* Randomness comes only from the xoshiro256** state passed in (:mod:`.rng`).
* ``nogil=True``: :mod:`mavsurv.planning.reproduce` runs trials on threads.
"""

from __future__ import annotations

import math

import numpy as np
from numba import int64, njit, uint64

from mavsurv.planning.learners.rng import next_u64
from mavsurv.planning.transitions import successor, successors

ALPHA_POWER, ALPHA_HARMONIC, ALPHA_ONE = 0, 1, 2
CRIT_DV, CRIT_FIXED, CRIT_RESIDUAL = 0, 1, 2
# out[] slots
OUT_STEPS, OUT_HIST, OUT_PHASES, OUT_CAPPED, OUT_ROUTE_LEN = 0, 1, 2, 3, 4
OUT_SIZE = 5
LOW32 = np.uint64(0xFFFFFFFF)
TWO_M53 = 1.0 / 9007199254740992.0
ALPHA_FLOOR = 1e-200


#: index of the lowest set bit of each 8-bit mask (0 for 0, never used)
_FIRST_BIT = np.array([0 if m == 0 else (m & -m).bit_length() - 1 for m in range(256)], dtype=np.int64)


@njit(cache=True, nogil=True, inline="always")
def _look_ahead(next_state, reward, values, s, gamma, offset):
    """(greedy action, max_a Q(s, a)): the first maximal action scanning cyclically from ``offset``.

    A random ``offset`` breaks ties at random.  Written without branches: the 8
    Q values, their exact maximum, a bit mask of the actions equal to it, the mask
    rotated by ``offset`` and its lowest set bit.  This equals a linear scan with
    ``q > best`` (tested) and measured 30 % faster; a ``greedy_v`` branch inside
    made it 2x slower, so the "v" rule has its own function chosen by the caller.
    """
    q0 = reward[s, 0] + gamma * values[next_state[s, 0]]
    q1 = reward[s, 1] + gamma * values[next_state[s, 1]]
    q2 = reward[s, 2] + gamma * values[next_state[s, 2]]
    q3 = reward[s, 3] + gamma * values[next_state[s, 3]]
    q4 = reward[s, 4] + gamma * values[next_state[s, 4]]
    q5 = reward[s, 5] + gamma * values[next_state[s, 5]]
    q6 = reward[s, 6] + gamma * values[next_state[s, 6]]
    q7 = reward[s, 7] + gamma * values[next_state[s, 7]]
    m = max(max(max(q0, q1), max(q2, q3)), max(max(q4, q5), max(q6, q7)))
    mask = (
        int64(q0 == m) | (int64(q1 == m) << 1) | (int64(q2 == m) << 2) | (int64(q3 == m) << 3)
        | (int64(q4 == m) << 4) | (int64(q5 == m) << 5) | (int64(q6 == m) << 6) | (int64(q7 == m) << 7)
    )
    rot = ((mask >> offset) | (mask << (8 - offset))) & 255
    return (_FIRST_BIT[rot] + offset) & 7, m


@njit(cache=True, nogil=True)
def _look_ahead_v(next_state, reward, values, s, gamma, offset):
    """As :func:`_look_ahead` but the greedy action maximises V(s') (terminal = 0)."""
    best_score = -np.inf
    best_a = 0
    q_max = -np.inf
    for k in range(8):
        a = (k + offset) & 7
        v = values[next_state[s, a]]
        q = reward[s, a] + gamma * v
        if v > best_score:
            best_score = v
            best_a = a
        q_max = max(q_max, q)
    return best_a, q_max


@njit(cache=True, nogil=True)
def learn_kernel(
    dense, next_state, reward, move, target_bit, popcount, model_i, model_f, s0, values, visits, alpha_now, c_lr,
    backup_max, alpha_mode, gamma, greedy_v, tie_random,
    n_random, learn_random, greedy_probs, criterion, phase_steps,
    n_u, n_c, c_avg, c_std, std_square, max_over_phase, dv_update_sum,
    reset_visits, visits_from, residual_tol, max_steps,
    rng, record, hist_iter, hist_dv, hist_avg, hist_std, phase_start, route_actions, out,
):
    """Run one learning trial in place on ``values``; returns the number of steps.

    ``out`` receives (steps, history length, phases started, capped flag,
    route length); ``route_actions`` the converged check episode's actions
    ("residual" criterion only).  Arguments mirror :class:`.params.LearnerParams`.
    """
    n_states = model_i[5]
    n_a = 8
    ns8 = np.empty((1, 8), dtype=np.int32)
    r8 = np.empty((1, 8), dtype=np.float64)
    n_term = values.shape[0] - 1
    n_phases = greedy_probs.shape[0]
    alpha_first = c_lr**visits_from
    alpha_now[:] = alpha_first
    stamp = np.full(n_states, -1, dtype=np.int64)
    t_idx = np.empty(n_u + 1, dtype=np.int64)
    t_old = np.empty(n_u + 1, dtype=np.float64)
    ring = np.zeros(n_c, dtype=np.float64)
    ep_actions = np.empty(route_actions.shape[0], dtype=np.int64)
    n_touched = 0
    batch = 0
    batch_upd = 0.0
    n_hist = 0
    win_n = 0
    win_pos = 0
    win_sum = 0.0
    win_sq = 0.0
    phase_max = 0.0
    capped = 0
    route_len = 0

    p = -1 if n_random > 0 else 0
    g = 0.0 if p < 0 else greedy_probs[0]
    learn = learn_random if p < 0 else True
    phase_begin = 0
    if p == 0:
        phase_start[0] = 0
    check_ep = criterion == CRIT_RESIDUAL and p == 0 and g >= 1.0
    ep_res = 0.0
    ep_len = 0
    s = s0
    pos0 = s0 % model_i[0]  # t = 0, mask = 0 at the start
    pos = pos0
    mask = int64(0)
    t_now = int64(0)
    step = 0
    to_batch = n_u  # steps left in the current ΔV batch (no modulo in the loop)
    while True:
        if step >= max_steps:
            capped = 1
            break
        # -- act ------------------------------------------------------------------
        # One 64-bit draw per step: the top 53 bits decide greedy vs random, the
        # low 32 bits pick the random action or the greedy scan's start (ties).
        u = next_u64(rng)
        pick = int64(((u & LOW32) * uint64(n_a)) >> uint64(32))
        if check_ep or g >= 1.0:
            is_greedy = True
        elif g <= 0.0:
            is_greedy = False
        else:
            is_greedy = float(u >> uint64(11)) * TWO_M53 < g
        a_g = 0
        q_max = 0.0
        if is_greedy or (backup_max and learn):
            if dense:  # small maps: the (n_states, 8) tables, one cached load per action
                tab_ns, tab_r, row = next_state, reward, s
            else:
                successors(move, target_bit, popcount, model_i, model_f, pos, mask, t_now, ns8, r8)
                tab_ns, tab_r, row = ns8, r8, int64(0)
            off = pick if tie_random else 0
            if greedy_v:
                a_g, q_max = _look_ahead_v(tab_ns, tab_r, values, row, gamma, off)
            else:
                a_g, q_max = _look_ahead(tab_ns, tab_r, values, row, gamma, off)
        a = a_g if is_greedy else pick
        if dense:
            ns = int64(next_state[s, a])
            r_a = reward[s, a]
            pos_next = pos
            mask_next = mask
        else:
            ns, r_a, pos_next, mask_next = successor(
                move, target_bit, popcount, model_i, model_f, pos, mask, t_now, a
            )
        d = ns == n_term
        # -- learn ----------------------------------------------------------------
        if learn:
            old = values[s]
            if backup_max or (is_greedy and not greedy_v):
                # the look-ahead already computed r + γV(s') of the greedy action,
                # bit for bit; reusing it takes a dependent load off the step
                target = q_max
            else:
                target = r_a + gamma * values[ns]
            if alpha_mode == ALPHA_ONE:
                new = target
            else:
                if alpha_mode == ALPHA_POWER:
                    # α = C_lr^N_s kept per state as a running product, because a
                    # pow() per step cost more than the rest of the step.  Below
                    # ALPHA_FLOOR α is flushed to 0: denormal arithmetic is ~100x slower
                    # and such an α moves V by under 1e-200 times the TD error.
                    alpha = alpha_now[s]
                    nxt_alpha = alpha * c_lr
                    alpha_now[s] = nxt_alpha if nxt_alpha >= ALPHA_FLOOR else 0.0
                else:
                    n = visits[s] + visits_from
                    visits[s] += 1
                    alpha = 1.0 / (n if n > 0 else 1)
                new = old + alpha * (target - old)
            values[s] = new
            diff = abs(new - old)
            # record s at its first touch in this batch, without a branch (an
            # unpredictable one here cost ~20 ns a step): the slot is written
            # always and kept only if s is new
            t_idx[n_touched] = s
            t_old[n_touched] = old
            n_touched += stamp[s] != batch
            stamp[s] = batch
            batch_upd += diff
            if check_ep and diff > ep_res:
                ep_res = diff
        if check_ep and ep_len < ep_actions.shape[0]:
            ep_actions[ep_len] = a
            ep_len += 1
        step += 1
        phase_done = False
        # -- episode end ----------------------------------------------------------
        if d:
            s = s0
            pos = pos0
            mask = int64(0)
            t_now = int64(0)
            if criterion == CRIT_RESIDUAL and p >= 0:
                if check_ep and ep_res <= residual_tol:
                    phase_done = True
                    route_len = ep_len
                    for k in range(ep_len):
                        route_actions[k] = ep_actions[k]
                # explore and check episodes alternate unless the phase is greedy
                check_ep = True if g >= 1.0 else not check_ep
            ep_res = 0.0
            ep_len = 0
        else:
            s = ns
            pos = pos_next
            mask = mask_next
            t_now += 1
        # -- ΔV batch -------------------------------------------------------------
        to_batch -= 1
        if to_batch == 0:
            to_batch = n_u
            if dv_update_sum:
                dv = batch_upd
            else:
                dv = 0.0
                for k in range(n_touched):
                    dv += abs(values[t_idx[k]] - t_old[k])
            n_touched = 0
            batch += 1
            batch_upd = 0.0
            avg = np.nan
            sd = np.nan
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
                win_pos += 1
                if win_pos == n_c:
                    win_pos = 0
                phase_max = max(phase_max, dv)
                if win_n == n_c:
                    m = phase_max if max_over_phase else np.max(ring)
                    mu = win_sum / n_c
                    if std_square:
                        var = (win_sq - win_sum * mu) / (n_c - 1)
                    else:  # eq. 5 as printed: the deviations are not squared
                        var = (win_sum - n_c * mu) / (n_c - 1)
                    var = max(var, 0.0)
                    if m > 0.0:
                        avg = mu / m * 100.0
                        sd = math.sqrt(var) / m * 100.0
                    else:
                        avg = 0.0
                        sd = 0.0
                    if criterion == CRIT_DV and avg <= c_avg and sd <= c_std:
                        phase_done = True
            if record and n_hist < hist_iter.shape[0]:
                hist_iter[n_hist] = step
                hist_dv[n_hist] = dv
                hist_avg[n_hist] = avg
                hist_std[n_hist] = sd
                n_hist += 1
        if p < 0:
            if step >= n_random:
                phase_done = True
        elif criterion == CRIT_FIXED and step - phase_begin >= phase_steps[p]:
            phase_done = True
        # -- next phase -----------------------------------------------------------
        if phase_done:
            p += 1
            if p >= n_phases:
                break
            phase_start[p] = step
            phase_begin = step
            g = greedy_probs[p]
            learn = True
            win_n = 0
            win_pos = 0
            win_sum = 0.0
            win_sq = 0.0
            phase_max = 0.0
            if reset_visits:
                visits[:] = 0
                alpha_now[:] = alpha_first
            if criterion == CRIT_RESIDUAL:
                # a phase starting between episodes opens with a check if greedy
                check_ep = s == s0 and g >= 1.0
                ep_res = 0.0
                ep_len = 0
    out[OUT_STEPS] = step
    out[OUT_HIST] = n_hist
    out[OUT_PHASES] = min(p + 1, n_phases) if p >= 0 else 0
    out[OUT_CAPPED] = capped
    out[OUT_ROUTE_LEN] = route_len
    return step


@njit(cache=True, nogil=True)
def greedy_route(move, target_bit, popcount, model_i, model_f, s0, values, gamma, greedy_v, actions_out):
    """Greedy rollout from ``s0`` (ties to the lowest action); returns (length, reward)."""
    ns8 = np.empty((1, 8), dtype=np.int32)
    r8 = np.empty((1, 8), dtype=np.float64)
    pos = s0 % model_i[0]
    mask = int64(0)
    t = int64(0)
    total = 0.0
    n = 0
    for _ in range(actions_out.shape[0]):
        successors(move, target_bit, popcount, model_i, model_f, pos, mask, t, ns8, r8)
        if greedy_v:
            a, _q = _look_ahead_v(ns8, r8, values, 0, gamma, 0)
        else:
            a, _q = _look_ahead(ns8, r8, values, 0, gamma, 0)
        actions_out[n] = a
        n += 1
        total += r8[0, a]
        if ns8[0, a] == values.shape[0] - 1:
            break
        _ns, _r, pos, mask = successor(move, target_bit, popcount, model_i, model_f, pos, mask, t, a)
        t += 1
    return n, total
