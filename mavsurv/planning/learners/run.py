"""One learning trial: prepare the kernel's arrays, run it, wrap the result."""

from __future__ import annotations

import math
import threading
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from mavsurv.planning.convergence import LearnHistory
from mavsurv.planning.learners import kernel as K
from mavsurv.planning.learners.bounds import initial_values
from mavsurv.planning.learners.params import LearnerParams
from mavsurv.planning.learners.rng import seed_state
from mavsurv.planning.mdp import PatrolMDP

#: Up to this many states the kernel reads the dense (n_states, 8) tables (136 bytes a
#: state, ~3x faster while they fit the caches); above it, it computes transitions.
DENSE_KERNEL_STATES = 1_000_000
#: Steps per kernel call when a trial reports progress (~2.5 ms on the paper map;
#: docs/performance.md, "Chunked runs").
PROGRESS_CHUNK_STEPS = 100_000
#: Position of ``stop_at`` in :attr:`KernelCall.args` (the kernel's signature).
STOP_AT_ARG = 29
_ALPHA = {"power": K.ALPHA_POWER, "harmonic": K.ALPHA_HARMONIC, "one": K.ALPHA_ONE}
_CRIT = {"dv": K.CRIT_DV, "fixed": K.CRIT_FIXED, "residual": K.CRIT_RESIDUAL}
#: Stand-ins for the dense tables when the kernel computes transitions (never read).
_NO_TABLE_NS = np.zeros((1, 8), dtype=np.int32)
_NO_TABLE_R = np.zeros((1, 8), dtype=np.float64)
#: Initial value tables kept per MDP (maps up to DENSE_KERNEL_STATES): reproduce runs
#: 500 trials on one MDP, and the "bound" table took ~10 ms to build, 3x the trial itself.
_INITIAL: weakref.WeakKeyDictionary[PatrolMDP, dict[str, npt.NDArray[np.float64]]] = weakref.WeakKeyDictionary()
_INITIAL_LOCK = threading.Lock()


@dataclass(frozen=True, slots=True, kw_only=True)
class LearnOutcome:
    """The result of one trial.

    Attributes:
        values: the learned state-value table.
        steps: environment steps taken (the paper's "iterations").
        actions: the greedy route's actions (from the converged check episode for
            the "residual" criterion, else the greedy rollout, ties to the lowest action).
        reward: undiscounted paper reward of that route.
        phases_run: ε phases started.
        capped: the run stopped at ``max_steps`` instead of by its criterion.
        history: ΔV history, or None when ``record_history`` is off.
        rtdp: the :class:`~mavsurv.planning.learners.rtdp.RtdpOutcome` (bounds, trials) of
            the RTDP learner, None for the kernel's methods.
    """

    values: npt.NDArray[np.float64]
    steps: int
    actions: tuple[int, ...]
    reward: float
    phases_run: int
    capped: bool
    history: LearnHistory | None
    rtdp: Any = None


def learn_relaxed(
    mdp: PatrolMDP, params: LearnerParams, seed: int, progress: Callable[[int, int], None] | None = None,
) -> LearnOutcome:
    """:func:`learn` for ``init="relaxed"``: the RTDP learner of :mod:`.rtdp`.

    ``values`` holds the learned values where trials went and 0 elsewhere (unlearned
    states are worth their bound, not 0); ``history`` is the per-trial ΔV.
    """
    from mavsurv.planning.learners.rtdp import learn_rtdp

    out = learn_rtdp(mdp, seed, max_steps=params.max_steps, residual_tol=params.residual_tol,
                     progress=progress, record_history=params.record_history)
    return LearnOutcome(values=out.values, steps=out.steps, actions=out.actions, reward=out.reward,
                        phases_run=1, capped=not out.converged,
                        history=out.history if params.record_history else None, rtdp=out)


def learn(
    mdp: PatrolMDP, params: LearnerParams, seed: int, *, dense: bool | None = None,
    progress: Callable[[int, int], None] | None = None, chunk_steps: int | None = None,
) -> LearnOutcome:
    """Run one learning trial of ``params`` on ``mdp`` with ``seed``.

    ``dense`` chooses how the kernel reads the model: the dense tables (fast on
    small maps) or transitions computed from the move table (any size); None picks
    by size (:data:`DENSE_KERNEL_STATES`).  Both give bit-identical results.

    ``chunk_steps`` runs the kernel in calls of that many steps (default: one call,
    or :data:`PROGRESS_CHUNK_STEPS` when ``progress`` is given), each resuming where
    the last stopped, so the result is bit-identical to one call; ``progress(steps
    done, budget)`` is called before the first and after each chunk, the budget being
    :func:`step_budget`.  The RTDP learner (``init="relaxed"``) reports its own way.
    """
    if mdp.rewards.invalid_move != params.invalid_move:
        raise ValueError(
            f"params.invalid_move={params.invalid_move!r} but the MDP was built with "
            f"{mdp.rewards.invalid_move!r}."
        )
    if mdp.n_actions != 8:
        raise ValueError(f"the kernel needs the 8 king moves, got {mdp.n_actions} actions.")
    if params.init == "relaxed":  # the RTDP learner (improved default), its own kernel
        return learn_relaxed(mdp, params, seed, progress)
    if chunk_steps is not None and chunk_steps < 1:
        raise ValueError(f"chunk_steps={chunk_steps} not understood.")
    chunked = progress is not None or chunk_steps is not None
    call = kernel_call(mdp, params, seed, dense, resumable=chunked)
    if chunked:
        _run_chunked(call, params, progress, chunk_steps or PROGRESS_CHUNK_STEPS)
    else:
        call.kernel(*call.args)
    values, out, route = call.values, call.out, call.route
    hist_iter, hist_dv, hist_avg, hist_std = call.history
    phase_start = call.phase_start
    steps, n_h, n_ph = int(out[K.OUT_STEPS]), int(out[K.OUT_HIST]), int(out[K.OUT_PHASES])
    route_len = int(out[K.OUT_ROUTE_LEN])
    if route_len > 0:
        actions = tuple(int(a) for a in route[:route_len])
        reward = mdp.evaluate_actions(list(actions))
    else:
        # the greedy rollout (ties to the lowest action) is at most a horizon of look-aheads:
        # done in NumPy/Python, so a method compiles one numba function, not two
        if call.dense:
            actions = _greedy_dense(mdp, values, float(params.gamma), params.greedy == "v")
        else:
            actions = tuple(mdp.rollout(values[:-1], float(params.gamma), greedy=params.greedy)[2])
        reward = mdp.evaluate_actions(list(actions))
    history = None
    if params.record_history:
        has_criteria = params.phase_criterion == "dv"
        history = LearnHistory(
            dv_iterations=hist_iter[:n_h].copy(), dv=hist_dv[:n_h].copy(),
            avg_pct=hist_avg[:n_h].copy(), std_pct=hist_std[:n_h].copy(),
            phase_starts=[(int(phase_start[i]), float(params.phases[i])) for i in range(n_ph)],
            c_avg=params.c_avg if has_criteria else math.nan,
            c_std=params.c_std if has_criteria else math.nan,
            n_random=params.n_random,
        )
    return LearnOutcome(
        values=values[:-1], steps=steps, actions=actions, reward=reward, phases_run=n_ph,
        capped=bool(out[K.OUT_CAPPED]), history=history,
    )


def step_budget(params: LearnerParams) -> int:
    """The most steps a kernel run of ``params`` can take: its fixed schedule, else its cap."""
    if params.phase_criterion == "fixed" and params.phase_steps is not None:
        n = len(params.greedy_probs)
        return min(params.max_steps, params.n_random + sum(params.phase_steps[:n]))
    return params.max_steps


def _run_chunked(call: KernelCall, params: LearnerParams, progress: Callable[[int, int], None] | None,
                 chunk_steps: int) -> None:
    """Run ``call`` to its end in kernel calls of ``chunk_steps`` steps, reporting after each."""
    budget = step_budget(params)
    args = list(call.args)
    carry = call.carry
    if progress is not None:
        progress(0, budget)
    while not carry[K.C_FINISHED]:
        args[STOP_AT_ARG] = np.int64(min(int(carry[K.C_STEP]) + chunk_steps, params.max_steps))
        call.kernel(*args)
        if progress is not None:
            progress(min(int(carry[K.C_STEP]), budget), budget)


class KernelCall(NamedTuple):
    """One prepared kernel call: the compiled kernel, its arguments and the arrays it fills."""

    kernel: Any
    args: tuple[Any, ...]
    values: npt.NDArray[np.float64]
    out: npt.NDArray[np.int64]
    route: npt.NDArray[np.int64]
    history: tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]
    phase_start: npt.NDArray[np.int64]
    dense: bool
    carry: npt.NDArray[np.int64]


def kernel_call(
    mdp: PatrolMDP, params: LearnerParams, seed: int, dense: bool | None = None, *, resumable: bool = False,
) -> KernelCall:
    """The kernel specialisation of ``params`` and its arguments for one trial (nothing run yet).

    ``resumable``: the specialisation that runs in chunks (``args[STOP_AT_ARG]`` is the
    step to stop at, ``carry`` the loop's state); else one call runs the trial whole.
    """
    values = _initial(mdp, params.init)  # + the terminal sentinel, value 0
    # Per-state learning rates or visit counts only where the rule needs them (8 bytes a state each).
    visits = np.zeros(mdp.n_states if params.alpha == "harmonic" else 1, dtype=np.int64)
    alpha_now = np.empty(mdp.n_states if params.alpha == "power" else 1, dtype=np.float64)
    probs = np.asarray(params.greedy_probs, dtype=np.float64)
    phase_steps = np.asarray(params.phase_steps or (0,) * probs.size, dtype=np.int64)[: probs.size]
    n_hist = params.max_steps // params.n_u + 1 if params.record_history else 0
    hist_iter = np.zeros(n_hist, dtype=np.int64)
    hist_dv = np.zeros(n_hist, dtype=np.float64)
    hist_avg = np.zeros(n_hist, dtype=np.float64)
    hist_std = np.zeros(n_hist, dtype=np.float64)
    phase_start = np.zeros(probs.size, dtype=np.int64)
    route = np.zeros(mdp.horizon, dtype=np.int64)
    out = np.zeros(K.OUT_SIZE, dtype=np.int64)
    rng = seed_state(seed)
    carry = np.zeros(K.CARRY_SIZE, dtype=np.int64)  # the loop's state between chunks: a new run
    model_i, model_f = mdp.kernel_model
    if dense is None:
        dense = mdp.n_states <= DENSE_KERNEL_STATES
    if dense:
        tab_ns, tab_r = mdp.next_state_or_terminal, mdp.reward
    else:
        tab_ns, tab_r = _NO_TABLE_NS, _NO_TABLE_R
    kernel = K.learn_kernel_for(dense, params.backup == "max", _ALPHA[params.alpha], params.greedy == "v",
                                _CRIT[params.phase_criterion], resumable)
    args = (
        tab_ns, tab_r, mdp.move, mdp.target_bit, mdp.popcount, model_i, model_f,
        np.int64(mdp.initial_state), values, visits, alpha_now, float(params.c_lr),
        float(params.gamma), params.tie_break == "random",
        np.int64(params.n_random), bool(params.learn_random_steps), probs, phase_steps,
        np.int64(params.n_u), np.int64(params.n_c_window), float(params.c_avg), float(params.c_std),
        bool(params.std_square), params.dv_max_over == "phase", params.dv_mode == "update_sum",
        bool(params.reset_visits_each_phase), np.int64(params.visits_from), float(params.residual_tol),
        np.int64(params.max_steps), np.int64(params.max_steps), carry, np.zeros(K.CARRY_F_SIZE, dtype=np.float64),
        rng, bool(params.record_history),
        hist_iter, hist_dv, hist_avg, hist_std, phase_start, route, out,
        # scratch: first-touch stamps, the batch's touched states, the N_c window,
        # the check episode's actions, one row of computed successors
        np.full(mdp.n_states, -1, dtype=np.int64), np.empty(params.n_u + 1, dtype=np.int64),
        np.empty(params.n_u + 1, dtype=np.float64), np.zeros(params.n_c_window, dtype=np.float64),
        np.empty(mdp.horizon, dtype=np.int64), np.empty((1, 8), dtype=np.int32), np.empty((1, 8), dtype=np.float64),
    )
    return KernelCall(kernel=kernel, args=args, values=values, out=out, route=route,
                      history=(hist_iter, hist_dv, hist_avg, hist_std), phase_start=phase_start,
                      dense=bool(dense), carry=carry)


def _initial(mdp: PatrolMDP, init: str) -> npt.NDArray[np.float64]:
    """A fresh copy of the initial value table ``init`` with the terminal sentinel (built once per small MDP)."""
    if mdp.n_states > DENSE_KERNEL_STATES:
        return initial_values(mdp, init, extra=1)
    with _INITIAL_LOCK:
        tables = _INITIAL.setdefault(mdp, {})
        if init not in tables:
            tables[init] = initial_values(mdp, init, extra=1)
            tables[init].flags.writeable = False
        return tables[init].copy()


def _greedy_dense(mdp: PatrolMDP, values: npt.NDArray[np.float64], gamma: float, greedy_v: bool) -> tuple[int, ...]:
    """The greedy route's actions on the dense tables: per step ``argmax_a r + γV(s')`` (or ``V(s')``),
    ties to the lowest action, the same float operations as the kernel's look-ahead.

    ``values`` holds the terminal sentinel (value 0) last, as the kernel's table does.
    """
    ns_tab, r_tab = mdp.next_state_or_terminal, mdp.reward
    s, n_term = mdp.initial_state, mdp.n_states
    actions: list[int] = []
    for _ in range(mdp.horizon):
        nxt = ns_tab[s]
        score = values[nxt] if greedy_v else r_tab[s] + gamma * values[nxt]
        a = int(np.argmax(score))
        actions.append(a)
        if nxt[a] == n_term:
            break
        s = int(nxt[a])
    return tuple(actions)
