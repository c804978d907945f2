"""The numba learning kernel: one loop for the paper's method, the scheduled
baseline and the improved planner, specialised per method at compile time.

Design notes (why it looks like this):

* One source, a few compiled specialisations.  :func:`learn_kernel_for` builds the
  loop with its structural choices (dense tables or computed transitions, TD or max
  backup, the learning-rate rule, the greedy rule, the phase criterion) as closure constants, so
  numba prunes the branches a method does not take and LLVM sees a loop with only
  the work that method does.  A single loop selecting them by runtime flags was
  1.3-1.5x slower on the paper map (``docs/performance.md``): the computed-transition
  path and its carried (cell, mask, t) stayed live in the dense loop.  Each
  specialisation compiles lazily, the first time a method runs, and is cached on
  disk by numba (the cache key includes the closure constants).
* The MDP is deterministic and tabular.  Small maps read the dense ``(n_states, 8)``
  tables (one cached load per action); beyond ``DENSE_KERNEL_STATES`` the kernel
  computes transitions (:mod:`mavsurv.planning.transitions`) from the per-cell move
  table, where the corner rule is already applied (-1 = illegal), so memory is the
  value table alone (8 bytes a state) and 10 M-state maps fit.
* Episode ends are a sentinel state ``n_states`` whose value stays 0, so the
  look-ahead ``r + γV(s')`` has no branch; ``values`` has ``n_states + 1`` entries.
* ΔV is computed per N_u batch from the states touched in that batch only
  (their value at first touch is saved), so it costs O(N_u), never O(n_states).
* Criteria (4) and (5) use running sums over a ring buffer of the last N_c
  ΔV values, so checking them costs O(1) per batch.
* The kernel allocates nothing and calls no NumPy function: its scratch arrays come
  from the caller (:mod:`.run`), which keeps its compile time down.
* Randomness comes only from the xoshiro256** state passed in (:mod:`.rng`).
* Resumable on request: the ``resumable`` specialisation keeps the loop's state in ``carry``
  between calls, so ``plan`` runs a trial in chunks of steps and reports progress (the cap's
  test also ends a chunk); batch trials (``reproduce``) use the one-call specialisation,
  whose loop starts from literal state (``docs/performance.md``, "Chunked runs").
* ``nogil=True``: :mod:`mavsurv.planning.reproduce` runs trials on threads.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
from numba import int64, njit, uint64

from mavsurv.planning.learners.rng import next_u64
from mavsurv.planning.transitions import successor, successors

ALPHA_POWER, ALPHA_HARMONIC, ALPHA_ONE = 0, 1, 2
CRIT_DV, CRIT_FIXED, CRIT_RESIDUAL = 0, 1, 2
# out[] slots
OUT_STEPS, OUT_HIST, OUT_PHASES, OUT_CAPPED, OUT_ROUTE_LEN = 0, 1, 2, 3, 4
OUT_SIZE = 5
# carry[] slots: the loop's state between chunks (integers in ``carry``, floats in ``carry_f``)
(C_STARTED, C_FINISHED, C_STEP, C_N_TOUCHED, C_BATCH, C_N_HIST, C_WIN_N, C_WIN_POS, C_CAPPED, C_ROUTE_LEN,
 C_P, C_PHASE_BEGIN, C_CHECK_EP, C_EP_LEN, C_S, C_POS, C_MASK, C_T_NOW, C_TO_BATCH) = range(19)
CARRY_SIZE = 19
CF_BATCH_UPD, CF_WIN_SUM, CF_WIN_SQ, CF_PHASE_MAX, CF_EP_RES = range(5)
CARRY_F_SIZE = 5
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


_KERNELS: dict[tuple[bool, bool, int, bool, int, bool], Any] = {}
_KERNELS_LOCK = threading.Lock()


def learn_kernel_for(
    dense: bool, backup_max: bool, alpha_mode: int, greedy_v: bool, criterion: int, resumable: bool = False,
) -> Any:
    """The compiled learning loop of one method's structure (built once per process).

    ``dense``: read the dense tables (else compute transitions); ``backup_max``: the
    Bellman-optimality backup (else TD(0)); ``alpha_mode``: ``ALPHA_*``; ``greedy_v``:
    the greedy action maximises V(s') (else r + γV(s')); ``criterion``: ``CRIT_*``;
    ``resumable``: the run may be split into chunks (``stop_at`` and ``carry`` are read),
    else one call runs it whole.  Everything else is a runtime argument.
    """
    key = (bool(dense), bool(backup_max), int(alpha_mode), bool(greedy_v), int(criterion), bool(resumable))
    with _KERNELS_LOCK:
        kern = _KERNELS.get(key)
        if kern is None:
            kern = _KERNELS[key] = _make_learn_kernel(*key)
    return kern


def dispatchers() -> list[Any]:
    """Every numba dispatcher of this module built so far (for cache statistics)."""
    with _KERNELS_LOCK:
        return [_look_ahead, _look_ahead_v, next_u64, *_KERNELS.values()]


def _make_learn_kernel(
    dense: bool, backup_max: bool, alpha_mode: int, greedy_v: bool, criterion: int, resumable: bool,
) -> Any:
    """Build :func:`learn_kernel` with its six structural choices fixed (see the module notes)."""
    residual = criterion == CRIT_RESIDUAL

    @njit(cache=True, nogil=True)
    def learn_kernel(
        next_state, reward, move, target_bit, popcount, model_i, model_f, s0, values, visits, alpha_now,
        c_lr, gamma, tie_random,
        n_random, learn_random, greedy_probs, phase_steps,
        n_u, n_c, c_avg, c_std, std_square, max_over_phase, dv_update_sum,
        reset_visits, visits_from, residual_tol, max_steps, stop_at, carry, carry_f,
        rng, record, hist_iter, hist_dv, hist_avg, hist_std, phase_start, route_actions, out,
        stamp, t_idx, t_old, ring, ep_actions, ns8, r8,
    ):
        """Run one learning trial in place on ``values``, or its next chunk; returns the steps taken so far.

        Resumable specialisation: the run stops at ``stop_at`` steps (or before, when it
        ends) and keeps its whole loop state in ``carry``/``carry_f`` (zeros for a new
        run; ``carry[C_FINISHED]`` once it has ended), so calling it again resumes
        exactly where it stopped: the chunks of a run give the same tables, bit for
        bit, as the one-call specialisation, which ignores ``stop_at`` and ``carry``.
        ``out`` receives (steps, history length, phases started, capped flag,
        route length); ``route_actions`` the converged check episode's actions
        ("residual" criterion only).  Arguments mirror :class:`.params.LearnerParams`;
        ``stamp`` (n_states, all -1), ``t_idx``/``t_old`` (N_u + 1), ``ring`` (N_c
        window, zeros), ``ep_actions`` (horizon) and ``ns8``/``r8`` ((1, 8)) are scratch.
        """
        n_term = values.shape[0] - 1
        n_phases = greedy_probs.shape[0]
        alpha_first = c_lr**visits_from
        pos0 = s0 % model_i[0]  # t = 0, mask = 0 at the start
        if not resumable or carry[C_STARTED] == 0:  # a new run
            if alpha_mode == ALPHA_POWER:
                for i in range(alpha_now.shape[0]):
                    alpha_now[i] = alpha_first
            if n_random == 0:
                phase_start[0] = 0
        if resumable:  # the loop's state as the last chunk left it (zeros for a new run)
            if carry[C_STARTED] == 0:
                carry[C_STARTED], carry[C_P], carry[C_S], carry[C_POS], carry[C_TO_BATCH] = (
                    1, -1 if n_random > 0 else 0, s0, pos0, n_u)
                carry[C_CHECK_EP] = residual and n_random == 0 and greedy_probs[0] >= 1.0
            n_touched, batch, n_hist, win_n, win_pos = (
                carry[C_N_TOUCHED], carry[C_BATCH], carry[C_N_HIST], carry[C_WIN_N], carry[C_WIN_POS])
            capped, route_len, p, phase_begin, ep_len = (
                carry[C_CAPPED], carry[C_ROUTE_LEN], carry[C_P], carry[C_PHASE_BEGIN], carry[C_EP_LEN])
            s, pos, mask, t_now, step, to_batch = (
                carry[C_S], carry[C_POS], carry[C_MASK], carry[C_T_NOW], carry[C_STEP], carry[C_TO_BATCH])
            batch_upd, win_sum, win_sq, phase_max, ep_res = (
                carry_f[CF_BATCH_UPD], carry_f[CF_WIN_SUM], carry_f[CF_WIN_SQ], carry_f[CF_PHASE_MAX],
                carry_f[CF_EP_RES])
            check_ep = residual and carry[C_CHECK_EP] != 0  # a constant False where no check episodes run
            limit = min(stop_at, max_steps)
        else:  # one call runs the whole trial: the state starts as literals, which the
            # compiler exploits (reading it from ``carry`` cost 5-9 % of the speed)
            n_touched, batch, n_hist, win_n, win_pos = 0, 0, 0, 0, 0
            capped, route_len, p, phase_begin, ep_len = 0, 0, -1 if n_random > 0 else 0, 0, 0
            s, pos, mask, t_now, step = s0, pos0, int64(0), int64(0), 0
            to_batch = n_u  # steps left in the current ΔV batch (no modulo in the loop)
            batch_upd, win_sum, win_sq, phase_max, ep_res = 0.0, 0.0, 0.0, 0.0, 0.0
            check_ep = residual and p == 0 and greedy_probs[0] >= 1.0
            limit = max_steps
        g = 0.0 if p < 0 else greedy_probs[p]
        learn = learn_random if p < 0 else True
        finished = False
        while True:
            if step >= limit:  # one test a step for the cap and the chunk's end
                if step >= max_steps:
                    capped = 1
                    finished = True
                break
            # -- act --------------------------------------------------------------
            # One 64-bit draw per step: the top 53 bits decide greedy vs random, the
            # low 32 bits pick the random action or the greedy scan's start (ties).
            u = next_u64(rng)
            pick = int64(((u & LOW32) * uint64(8)) >> uint64(32))
            if check_ep or g >= 1.0:
                is_greedy = True
            elif g <= 0.0:
                is_greedy = False
            else:
                is_greedy = float(u >> uint64(11)) * TWO_M53 < g
            a_g = 0
            q_max = 0.0
            if is_greedy or (backup_max and learn):
                off = pick if tie_random else 0
                if dense:  # small maps: the (n_states, 8) tables, one cached load per action
                    if greedy_v:
                        a_g, q_max = _look_ahead_v(next_state, reward, values, s, gamma, off)
                    else:
                        a_g, q_max = _look_ahead(next_state, reward, values, s, gamma, off)
                else:
                    successors(move, target_bit, popcount, model_i, model_f, pos, mask, t_now, ns8, r8)
                    if greedy_v:
                        a_g, q_max = _look_ahead_v(ns8, r8, values, 0, gamma, off)
                    else:
                        a_g, q_max = _look_ahead(ns8, r8, values, 0, gamma, off)
            a = a_g if is_greedy else pick
            if dense:
                ns = int64(next_state[s, a])
            else:
                ns, r_a, pos_next, mask_next = successor(
                    move, target_bit, popcount, model_i, model_f, pos, mask, t_now, a
                )
            d = ns == n_term
            # -- learn ------------------------------------------------------------
            if learn:
                old = values[s]
                if backup_max or (is_greedy and not greedy_v):
                    # the look-ahead already computed r + γV(s') of the greedy action,
                    # bit for bit; reusing it takes a dependent load off the step
                    target = q_max
                elif dense:
                    target = reward[s, a] + gamma * values[ns]
                else:
                    target = r_a + gamma * values[ns]
                if alpha_mode == ALPHA_ONE:
                    new = target
                else:
                    if alpha_mode == ALPHA_POWER:
                        # α = C_lr^N_s kept per state as a running product, because a
                        # pow() per step cost more than the rest of the step.  Below
                        # ALPHA_FLOOR α is flushed to 0: denormal arithmetic is ~100x
                        # slower and such an α moves V by under 1e-200 times the TD error.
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
                if residual and check_ep and diff > ep_res:
                    ep_res = diff
            if residual and check_ep and ep_len < ep_actions.shape[0]:
                ep_actions[ep_len] = a
                ep_len += 1
            step += 1
            phase_done = False
            # -- episode end ------------------------------------------------------
            if d:
                s = s0
                if not dense:
                    pos = pos0
                    mask = int64(0)
                    t_now = int64(0)
                if residual and p >= 0:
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
                if not dense:
                    pos = pos_next
                    mask = mask_next
                    t_now += 1
            # -- ΔV batch ---------------------------------------------------------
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
                        if max_over_phase:
                            m = phase_max
                        else:
                            m = ring[0]
                            for k in range(1, n_c):
                                m = max(m, ring[k])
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
            # -- next phase -------------------------------------------------------
            if phase_done:
                p += 1
                if p >= n_phases:
                    finished = True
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
                    if alpha_mode == ALPHA_HARMONIC:
                        for i in range(visits.shape[0]):
                            visits[i] = 0
                    if alpha_mode == ALPHA_POWER:
                        for i in range(alpha_now.shape[0]):
                            alpha_now[i] = alpha_first
                if residual:
                    # a phase starting between episodes opens with a check if greedy
                    check_ep = s == s0 and g >= 1.0
                    ep_res = 0.0
                    ep_len = 0
        if resumable:
            carry[C_FINISHED], carry[C_STEP], carry[C_CHECK_EP] = finished, step, check_ep
            carry[C_N_TOUCHED], carry[C_BATCH], carry[C_N_HIST], carry[C_WIN_N], carry[C_WIN_POS] = (
                n_touched, batch, n_hist, win_n, win_pos)
            carry[C_CAPPED], carry[C_ROUTE_LEN], carry[C_P], carry[C_PHASE_BEGIN], carry[C_EP_LEN] = (
                capped, route_len, p, phase_begin, ep_len)
            carry[C_S], carry[C_POS], carry[C_MASK], carry[C_T_NOW], carry[C_TO_BATCH] = s, pos, mask, t_now, to_batch
            carry_f[CF_BATCH_UPD], carry_f[CF_WIN_SUM], carry_f[CF_WIN_SQ], carry_f[CF_PHASE_MAX] = (
                batch_upd, win_sum, win_sq, phase_max)
            carry_f[CF_EP_RES] = ep_res
        out[OUT_STEPS] = step
        out[OUT_HIST] = n_hist
        out[OUT_PHASES] = min(p + 1, n_phases) if p >= 0 else 0
        out[OUT_CAPPED] = capped
        out[OUT_ROUTE_LEN] = route_len
        return step

    return learn_kernel
