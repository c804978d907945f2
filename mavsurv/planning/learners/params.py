"""Learner parameters: one frozen record covering the paper's method, the
scheduled baseline of Junell et al. and the improved planner.

Every ambiguity of Lee & Cha (2020) is a field here, so a reading of the paper
is a value of :class:`LearnerParams`; ``docs/paper-decisions.md`` gives each
choice, why, and its measured effect.  Build the three methods' defaults with
:func:`paper_params`, :func:`scheduled_params` and :func:`improved_params`
(keyword overrides are applied with :func:`dataclasses.replace`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Literal

#: The paper's ε sequence: 0.0 to 1.0 in steps of 0.1 (Sec. III-B).
PAPER_PHASES: tuple[float, ...] = tuple(round(0.1 * i, 1) for i in range(11))

#: Table II, optimised values used for the paper's 500 trials.
PAPER_TUNED_C_LR = 0.891
PAPER_TUNED_C_AVG = 4.928
PAPER_TUNED_C_STD = 5.051
#: Nelder-Mead start (Table I gives C_lr = 0.85, the text of Sec. IV-A 0.90; see decisions).
PAPER_INITIAL_C_LR = 0.85
PAPER_INITIAL_C_LR_TEXT = 0.90
PAPER_INITIAL_C_AVG = 5.0
PAPER_INITIAL_C_STD = 5.0

#: The learning kernel's cap on environment steps (``LearnerParams.max_steps``).
DEFAULT_MAX_STEPS = 20_000_000

Backup = Literal["td", "max"]
Alpha = Literal["power", "harmonic", "one"]
Init = Literal["zero", "bound", "constant", "relaxed"]
Criterion = Literal["dv", "fixed", "residual"]


@dataclass(frozen=True, slots=True, kw_only=True)
class LearnerParams:
    """How one learning run behaves.

    Args:
        gamma: discount factor γ (Table I: 0.99).
        n_random: N_R, purely random steps before the first phase (Table I: 5000).
        learn_random_steps: whether the N_R random steps update V.
        phases: ε of each phase, in order.
        epsilon_meaning: "greedy" — ε is the probability of the greedy action, as the
            paper uses it (ε = 0 explores at random, ε = 1 is greedy); "random" — the
            textbook reading (ε = probability of a random action) applied to the same
            0 → 1 sequence.
        backup: "td" — the paper's TD(0) sample backup ``V(s) += α[r + γV(s') − V(s)]``;
            "max" — a Bellman-optimality backup ``V(s) = max_a r(s,a) + γV(s'(a))`` over
            the known deterministic afterstate model (the greedy rule already needs it).
        alpha: "power" — α = C_lr^N_s (eq. 3); "harmonic" — α = 1/N_s (eq. 7);
            "one" — α = 1 (exact for the "max" backup on a deterministic model).
        c_lr: C_lr of eq. 3.
        visits_from: N_s of the first visit of a state in a phase (0 gives α = 1 first).
        reset_visits_each_phase: reset N_s at each phase start ("reset learning rate").
        greedy: "q" — greedy = argmax_a r + γV(s'); "v" — argmax_a V(s') ("the action
            which leads to the highest valued state", terminal successors count 0).
        tie_break: "random" — greedy scans the actions from a random offset, so ties go
            to a random action; "first" — ties go to the lowest action index.
        init: initial V: "zero"; "bound" — an admissible upper bound of the optimal
            value (reachable targets and destination by king distance); "constant" —
            the loose constant bound ``target_reward·N_T + dest_reward·N_T``; "relaxed" —
            the relaxation bound over target sequences and breadth-first distances
            (:mod:`.relaxed`), evaluated lazily: the RTDP learner of :mod:`.rtdp`, which
            takes only greedy trials with max backups, γ = 1 and the residual stop.
        phase_criterion: when a phase ends: "dv" — criteria (4) and (5) on ΔV;
            "fixed" — after ``phase_steps[i]`` steps (the scheduled baseline);
            "residual" — when a greedy check episode changes no value by more than
            ``residual_tol`` (with "max" backup and an upper-bound init this proves the
            greedy route optimal).
        n_u: N_u, steps per ΔV value (Table I: 100).
        n_c: N_c (Table I: "2,000 (= 20 * N_u)").
        n_c_unit: "steps" — N_c counts steps, so the window holds N_c / N_u ΔV values;
            "values" — the window holds N_c ΔV values.
        c_avg: C_avg (%), criterion (4).
        c_std: C_std (%), criterion (5).
        std_square: square the deviations in eq. 5 (the printed equation lacks it; the
            literal sum of deviations is 0, so the literal test always passes).
        dv_max_over: the ``max_j ΔV_{i,j}`` of eqs. 4/5: "phase" — over the phase so far;
            "window" — over the last N_c values.
        dv_mode: ΔV, "the summed difference of all values": "abs_change" — Σ_s |V_end(s) −
            V_start(s)| over one batch; "update_sum" — Σ of |ΔV(s)| of every update in the batch.
        learn_last_phase: run (and learn in) the ε = 1.0 phase; if False the run stops
            when the ε = 0.9 phase converges.
        phase_steps: steps per phase for the "fixed" criterion.
        residual_tol: value change below which a check episode counts as converged.
        max_steps: hard cap on environment steps (a safety net; the result says if hit).
        invalid_move: what a move off the map or into a no-fly cell does (see
            :class:`mavsurv.planning.mdp.RewardParams`).
        record_history: keep the ΔV history (for plots); off for batch trials.
    """

    gamma: float = 0.99
    n_random: int = 5000
    learn_random_steps: bool = True
    phases: tuple[float, ...] = PAPER_PHASES
    epsilon_meaning: Literal["greedy", "random"] = "greedy"
    backup: Backup = "td"
    alpha: Alpha = "power"
    c_lr: float = PAPER_TUNED_C_LR
    visits_from: int = 0
    reset_visits_each_phase: bool = True
    greedy: Literal["q", "v"] = "q"
    tie_break: Literal["random", "first"] = "random"
    init: Init = "zero"
    phase_criterion: Criterion = "dv"
    n_u: int = 100
    n_c: int = 2000
    n_c_unit: Literal["steps", "values"] = "steps"
    c_avg: float = PAPER_TUNED_C_AVG
    c_std: float = PAPER_TUNED_C_STD
    std_square: bool = True
    dv_max_over: Literal["phase", "window"] = "phase"
    dv_mode: Literal["abs_change", "update_sum"] = "abs_change"
    learn_last_phase: bool = True
    phase_steps: tuple[int, ...] | None = None
    residual_tol: float = 1e-9
    max_steps: int = DEFAULT_MAX_STEPS
    invalid_move: Literal["end", "stay"] = "end"
    record_history: bool = True

    def __post_init__(self) -> None:
        choices: dict[str, tuple[Any, ...]] = {
            "epsilon_meaning": ("greedy", "random"), "backup": ("td", "max"),
            "alpha": ("power", "harmonic", "one"), "greedy": ("q", "v"),
            "tie_break": ("random", "first"), "init": ("zero", "bound", "constant", "relaxed"),
            "phase_criterion": ("dv", "fixed", "residual"), "n_c_unit": ("steps", "values"),
            "dv_max_over": ("phase", "window"), "dv_mode": ("abs_change", "update_sum"),
            "invalid_move": ("end", "stay"), "visits_from": (0, 1),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}={getattr(self, name)!r} not understood.")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma={self.gamma} not understood.")
        if self.alpha == "power" and not 0.0 < self.c_lr <= 1.0:
            raise ValueError(f"c_lr={self.c_lr} not understood.")
        for name in ("c_avg", "c_std", "residual_tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}={v} not understood.")
        if self.n_random < 0 or self.n_u < 1 or self.n_c < 1 or self.max_steps < 1:
            raise ValueError("n_random, n_u, n_c or max_steps not understood.")
        if not self.phases or any(not 0.0 <= p <= 1.0 for p in self.phases):
            raise ValueError(f"phases={self.phases} not understood.")
        if self.phase_criterion == "fixed" and (
            self.phase_steps is None or len(self.phase_steps) != len(self.phases)
        ):
            raise ValueError("phase_steps must give one length per phase for phase_criterion='fixed'.")
        if self.init == "relaxed" and (
            self.backup, self.alpha, self.gamma, self.phases, self.phase_criterion, self.n_random, self.greedy
        ) != ("max", "one", 1.0, (1.0,), "residual", 0, "q"):
            raise ValueError("init='relaxed' is the RTDP learner: backup='max', alpha='one', gamma=1, "
                             "phases=(1.0,), phase_criterion='residual', n_random=0, greedy='q'.")
        if self.n_c_window < 2:
            raise ValueError(f"n_c={self.n_c} gives a window of {self.n_c_window} ΔV values; at least 2 needed.")

    @property
    def n_c_window(self) -> int:
        """Number of ΔV values in the criteria window."""
        return self.n_c if self.n_c_unit == "values" else self.n_c // self.n_u

    @property
    def greedy_probs(self) -> tuple[float, ...]:
        """Probability of the greedy action in each phase that is run."""
        probs = self.phases if self.epsilon_meaning == "greedy" else tuple(1.0 - p for p in self.phases)
        if not self.learn_last_phase and len(probs) > 1:
            probs = probs[:-1]
        return probs


def paper_params(**overrides: Any) -> LearnerParams:
    """The paper's proposed method, our careful literal reading, Table II values."""
    return replace(LearnerParams(), **overrides)


SCHEDULED_TOTAL_STEPS = 320_000


def scheduled_params(**overrides: Any) -> LearnerParams:
    """Junell et al.'s scheduled ε-greedy: α = 1/N_s, 11 equal phases, 320,000 steps in all.

    The N_R random steps count towards the 320,000; the rest is split evenly
    over the 11 ε values (the first phases take the remainder).
    """
    base = LearnerParams(alpha="harmonic", visits_from=1, phase_criterion="fixed",
                         phase_steps=_even_split(SCHEDULED_TOTAL_STEPS - 5000, len(PAPER_PHASES)))
    return replace(base, **overrides)


#: Backups the improved (RTDP) learner may take before it counts as capped; far above
#: what it needs on the maps measured (docs/performance.md, "Route objective at site scale").
IMPROVED_MAX_STEPS = 5_000_000


def improved_params(**overrides: Any) -> LearnerParams:
    """The default planner: RTDP, greedy trials with Bellman-optimality backups from the
    admissible relaxation bound, stopped by a residual-free greedy trial.

    ``init="bound"`` gives the previous default (variant F of ``docs/ablation.md``: the
    same trials in the learning kernel from the king-distance bound).
    """
    relaxed = overrides.get("init", "relaxed") == "relaxed"
    base = LearnerParams(
        gamma=1.0, n_random=0, phases=(1.0,), backup="max", alpha="one", init="relaxed",
        phase_criterion="residual", tie_break="random",
        max_steps=IMPROVED_MAX_STEPS if relaxed else DEFAULT_MAX_STEPS,
    )
    return replace(base, **overrides)


def _even_split(total: int, parts: int) -> tuple[int, ...]:
    q, r = divmod(total, parts)
    return tuple(q + (1 if i < r else 0) for i in range(parts))
