"""The paper's surveillance MDP as arrays built up front.

State = (position, visited-target mask, timestep) (Lee & Cha 2020, Sec. III-A):
``n_states = N_P * 2**N_T * N_TS``.  Actions are the 8 king moves of Table I.
Transitions are deterministic, so the whole model is three ``(n_states, 8)``
arrays: ``next_state`` (-1 where the episode ends), ``reward`` and ``done``.
Learners and the exact solver read these arrays; nothing steps a Python object.

Rewards (Sec. IV-A): entering a not-yet-visited target earns
``target_reward - penalty``; entering the destination earns
``destination_reward_per_target * visited - penalty``; the penalty is the number
of actions taken since the start of the episode times ``penalty_per_action``
(the paper's "/ 10").  The episode ends at the destination, at the horizon, or
(with ``invalid_move="end"``, the default) on a move off the map or into a
no-fly cell, which earns 0.  See ``docs/paper-decisions.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
import numpy.typing as npt

from mavsurv.planning.limits import MAX_DENSE_STATES, MAX_STATES, check_size
from mavsurv.survey.grid import KING_MOVES, Cell, move_allowed, move_table
from mavsurv.survey.survey_map import SurveyMap

InvalidMove = Literal["end", "stay"]
__all__ = ["MAX_STATES", "ExactSolution", "PatrolMDP", "RewardParams", "check_size", "optimum", "solve_exact"]


@dataclass(frozen=True, slots=True, kw_only=True)
class RewardParams:
    """Reward constants of the paper (Table I).

    Args:
        target_reward: reward for reaching a new target, before the penalty (5.0).
        destination_reward_per_target: destination reward per visited target (10.0).
        penalty_per_action: penalty per action taken since the episode start (1/10).
        invalid_move: what a move off the map or into a no-fly cell does:
            "end" ends the episode with reward 0 (the paper's Fig. 5 shows agents
            "going out of the map"); "stay" keeps the drone in place for one action.
    """

    target_reward: float = 5.0
    destination_reward_per_target: float = 10.0
    penalty_per_action: float = 0.1
    invalid_move: InvalidMove = "end"

    def __post_init__(self) -> None:
        for name in ("target_reward", "destination_reward_per_target", "penalty_per_action"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"{name}={v} not understood.")
        if self.invalid_move not in ("end", "stay"):
            raise ValueError(f"invalid_move={self.invalid_move!r} not understood.")


@dataclass(frozen=True, eq=False, kw_only=True)
class PatrolMDP:
    """Deterministic tabular MDP of one surveillance map.

    Build with :meth:`from_map`.  The model is kept compact: a per-cell move
    table and the target bits, from which any transition is computed
    (:meth:`step`, :meth:`block`, and the learning kernel), so its memory does not
    grow with ``2**targets x horizon``.  The dense ``(n_states, 8)`` arrays
    (:attr:`next_state`, :attr:`reward`, :attr:`done`) are built on demand for
    small maps (environment, reference learner, tests).

    Attributes:
        move: ``(n_cells, 8)`` int64, the destination cell of each king move, -1 where
            it is illegal (see :func:`~mavsurv.survey.grid.move_allowed`).
        target_bit: ``(n_cells,)`` int64, the visited-mask bit of the target on each cell (0: none).
        end_index: the destination cell's index.
        initial_state: the state at the start cell, no target visited, t = 0.
    """

    survey_map: SurveyMap
    rewards: RewardParams
    n_cells: int
    n_masks: int
    horizon: int
    move: npt.NDArray[np.int64]
    target_bit: npt.NDArray[np.int64]
    end_index: int
    initial_state: int

    n_actions: int = len(KING_MOVES)

    @property
    def n_states(self) -> int:
        """``N_P * 2**N_T * N_TS``."""
        return self.n_cells * self.n_masks * self.horizon

    @property
    def n_targets(self) -> int:
        """``N_T``: ``n_masks == 2**n_targets``."""
        return self.n_masks.bit_length() - 1

    @cached_property
    def popcount(self) -> npt.NDArray[np.float64]:
        """Number of visited targets of every mask, as float64 (for the destination reward)."""
        return np.array([bin(m).count("1") for m in range(self.n_masks)], dtype=np.float64)

    @cached_property
    def kernel_model(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        """The scalars the learning kernel computes transitions from.

        ``(ints, floats)``: ints = (n_cells, n_targets, horizon, end_index, stay, n_states),
        floats = (target_reward, destination_reward_per_target, penalty_per_action).
        """
        rp = self.rewards
        ints = np.array([self.n_cells, self.n_targets, self.horizon, self.end_index,
                         int(rp.invalid_move == "stay"), self.n_states], dtype=np.int64)
        floats = np.array([rp.target_reward, rp.destination_reward_per_target, rp.penalty_per_action],
                          dtype=np.float64)
        return ints, floats

    # -- transitions ------------------------------------------------------------------
    def block(self, t: int) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """Transitions of every state at timestep ``t``: ``(next_state, reward, done)``, each
        ``(n_cells * n_masks, 8)``, rows in state order; ``next_state`` is -1 where the episode ends.

        One vectorised formula, shared by the exact solver and the dense arrays; the
        kernel's scalar version computes the same floating-point operations in the
        same order, so its values are bit-identical.
        """
        if not 0 <= t < self.horizon:
            raise ValueError(f"t={t} not understood.")
        rp = self.rewards
        n_cells, n_masks = self.n_cells, self.n_masks
        local = np.arange(n_cells * n_masks, dtype=np.int64)
        pos = local % n_cells
        mask = local // n_cells
        t1 = t + 1
        penalty = t1 * rp.penalty_per_action
        n = local.size
        next_state = np.empty((n, self.n_actions), dtype=np.int64)
        reward = np.empty((n, self.n_actions), dtype=np.float64)
        done = np.empty((n, self.n_actions), dtype=bool)
        for a in range(self.n_actions):
            dest = self.move[pos, a]
            invalid = dest < 0
            if rp.invalid_move == "stay":
                dest = np.where(invalid, pos, dest)
            safe = np.where(dest < 0, 0, dest)
            bit = self.target_bit[safe]
            new_target = (bit != 0) & ((mask & bit) == 0)
            mask2 = mask | bit
            at_end = safe == self.end_index
            r = np.where(new_target, rp.target_reward - penalty, 0.0)
            r = r + np.where(at_end, rp.destination_reward_per_target * self.popcount[mask2] - penalty, 0.0)
            d = at_end | (t1 >= self.horizon)
            if rp.invalid_move == "end":
                r = np.where(invalid, 0.0, r)
                d = d | invalid
            nxt = (t1 * n_masks + mask2) * n_cells + safe
            next_state[:, a] = np.where(d, -1, nxt)
            reward[:, a] = r
            done[:, a] = d
        return next_state, reward, done

    def step(self, state: int, action: int) -> tuple[int, float, bool]:
        """One transition: ``(next state or -1, reward, episode ended)``."""
        rest, pos = divmod(state, self.n_cells)
        t, mask = divmod(rest, self.n_masks)
        if not 0 <= t < self.horizon:
            raise ValueError(f"state={state} not understood.")
        rp = self.rewards
        dest = int(self.move[pos, action])
        invalid = dest < 0
        if invalid:
            if rp.invalid_move == "end":
                return -1, 0.0, True
            dest = pos
        bit = int(self.target_bit[dest])
        mask2 = mask | bit
        t1 = t + 1
        penalty = t1 * rp.penalty_per_action
        at_end = dest == self.end_index
        r = (rp.target_reward - penalty if bit != 0 and mask & bit == 0 else 0.0) + (
            rp.destination_reward_per_target * float(self.popcount[mask2]) - penalty if at_end else 0.0)
        done = at_end or t1 >= self.horizon
        return (-1 if done else (t1 * self.n_masks + mask2) * self.n_cells + dest), r, done

    def _dense(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        if self.n_states > MAX_DENSE_STATES:
            raise ValueError(
                f"{self.n_states:,} states: the dense (n_states, 8) arrays are built only up to "
                f"{MAX_DENSE_STATES:,} states; use step()/block() instead.")
        blocks = [self.block(t) for t in range(self.horizon)]
        arrays = tuple(np.concatenate([b[k] for b in blocks]) for k in range(3))
        for arr in arrays:
            arr.flags.writeable = False
        return arrays  # type: ignore[return-value]

    @cached_property
    def _dense_arrays(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        return self._dense()

    @property
    def next_state(self) -> npt.NDArray[np.int64]:
        """Dense ``(n_states, 8)`` next states, -1 where the episode ends (small maps only)."""
        return self._dense_arrays[0]

    @property
    def reward(self) -> npt.NDArray[np.float64]:
        """Dense ``(n_states, 8)`` rewards (small maps only)."""
        return self._dense_arrays[1]

    @property
    def done(self) -> npt.NDArray[np.bool_]:
        """Dense ``(n_states, 8)`` episode-end flags (small maps only)."""
        return self._dense_arrays[2]

    @cached_property
    def next_state_or_terminal(self) -> npt.NDArray[np.int32]:
        """``next_state`` with every episode end mapped to ``n_states`` (the learners' terminal sentinel), int32."""
        arr = np.where(self.next_state < 0, self.n_states, self.next_state).astype(np.int32)
        arr.flags.writeable = False
        return arr

    # -- encoding ----------------------------------------------------------------------
    def encode(self, cell: Cell, mask: int, t: int) -> int:
        """(cell, visited mask, timestep) -> state index."""
        pos = self.survey_map.grid.index(cell)
        if not 0 <= mask < self.n_masks:
            raise ValueError(f"mask={mask} not understood.")
        if not 0 <= t < self.horizon:
            raise ValueError(f"t={t} not understood.")
        return (t * self.n_masks + mask) * self.n_cells + pos

    def decode(self, state: int) -> tuple[Cell, int, int]:
        """State index -> (cell, visited mask, timestep)."""
        if not 0 <= state < self.n_states:
            raise ValueError(f"state={state} not understood.")
        rest, pos = divmod(state, self.n_cells)
        t, mask = divmod(rest, self.n_masks)
        return self.survey_map.grid.cell(pos), mask, t

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_map(cls, survey_map: SurveyMap, rewards: RewardParams | None = None) -> PatrolMDP:
        """The MDP of ``survey_map``; refused (:class:`MapError`) before anything is allocated
        when its value tables would not fit the planner's memory limit.
        """
        rp = rewards or RewardParams()
        check_size(survey_map)
        g = survey_map.grid
        target_bit = np.zeros(g.n_cells, dtype=np.int64)  # bit of the target on each cell, 0 if none
        for i, c in enumerate(survey_map.target_cells):
            target_bit[g.index(c)] = 1 << i
        move = move_table(g, survey_map.no_fly)  # -1: off-grid, no-fly, or a diagonal clipping a no-fly corner
        move.flags.writeable = False
        target_bit.flags.writeable = False
        initial = g.index(survey_map.start)  # t = 0, mask = 0
        return cls(
            survey_map=survey_map, rewards=rp, n_cells=g.n_cells, n_masks=1 << survey_map.n_targets,
            horizon=survey_map.horizon, move=move, target_bit=target_bit, end_index=g.index(survey_map.end),
            initial_state=int(initial),
        )

    # -- policies ------------------------------------------------------------------------
    def q_values(self, values: npt.NDArray[np.float64], state: int, gamma: float) -> npt.NDArray[np.float64]:
        """One-step look-ahead ``r(s, a) + gamma * V(s')`` for every action."""
        q = np.empty(self.n_actions, dtype=np.float64)
        for a in range(self.n_actions):
            nxt, r, _ = self.step(state, a)
            q[a] = r + gamma * (values[nxt] if nxt >= 0 else 0.0)
        return q

    def rollout(
        self, values: npt.NDArray[np.float64], gamma: float = 0.99, *, greedy: str = "q"
    ) -> tuple[list[Cell], float, list[int]]:
        """Follow the greedy policy of ``values`` from the initial state.

        Args:
            values: a state-value table of length ``n_states``.
            gamma: discount used in the one-step look-ahead.
            greedy: "q" picks ``argmax_a r + gamma V(s')``; "v" picks the action
                leading to the highest-valued state (``argmax_a V(s')``, the
                paper's literal wording), terminal successors counting as 0.

        Returns:
            (cells visited from the start, undiscounted reward, actions).
        """
        s = self.initial_state
        cells = [self.survey_map.start]
        total = 0.0
        actions: list[int] = []
        g = self.survey_map.grid
        for _ in range(self.horizon):
            if greedy == "q":
                scores = self.q_values(values, s, gamma)
            else:
                succ = [self.step(s, a)[0] for a in range(self.n_actions)]
                scores = np.array([values[n] if n >= 0 else 0.0 for n in succ])
            a = int(np.argmax(scores))
            actions.append(a)
            nxt, r, done = self.step(s, a)
            total += r
            cell, _, _ = self.decode(s)
            dr, dc = KING_MOVES[a]
            new = (cell[0] + dr, cell[1] + dc)
            if move_allowed(g, self.survey_map.no_fly, cell, (dr, dc)):
                cells.append(new)
            elif self.rewards.invalid_move == "stay":
                cells.append(cell)
            if done:
                break
            s = nxt
        return cells, total, actions

    def evaluate_actions(self, actions: list[int]) -> float:
        """Undiscounted reward of an action sequence from the initial state."""
        s, total = self.initial_state, 0.0
        for a in actions:
            s, r, done = self.step(s, a)
            total += r
            if done:
                break
        return total


#: Up to this many states :func:`solve_exact` sweeps in numpy: numba would save under
#: 0.2 s there and costs about 0.5 s to compile on a cold cache.
NUMPY_EXACT_STATES = 1_000_000


def solve_exact(mdp: PatrolMDP, gamma: float = 1.0) -> npt.NDArray[np.float64]:
    """Optimal state values by backward induction over the timestep.

    The timestep is part of the state and every action advances it, so one sweep
    from ``t = N_TS - 1`` down to 0 is exact (the paper's "brute force" optimum).
    Up to :data:`NUMPY_EXACT_STATES` states it is the vectorised numpy sweep
    (:func:`solve_exact_blocks`, under ~0.4 s there, nothing to compile); beyond,
    numba over computed transitions (:mod:`mavsurv.planning.dp_kernel`, about 2x
    faster once compiled).  The two give identical values (tested).

    Args:
        mdp: the MDP.
        gamma: discount; 1.0 gives the undiscounted optimum the paper reports.
    """
    if mdp.n_states <= NUMPY_EXACT_STATES:
        return solve_exact_blocks(mdp, gamma)
    from mavsurv.planning.dp_kernel import backward_values  # numba: loaded on first use

    return backward_values(mdp.move, mdp.target_bit, mdp.popcount, mdp.kernel_model, gamma)


def solve_exact_blocks(mdp: PatrolMDP, gamma: float = 1.0) -> npt.NDArray[np.float64]:
    """:func:`solve_exact` in numpy, one timestep block at a time (the reference)."""
    values = np.zeros(mdp.n_states, dtype=np.float64)
    block = mdp.n_cells * mdp.n_masks
    for t in range(mdp.horizon - 1, -1, -1):
        nxt, reward, _ = mdp.block(t)
        v_next = np.where(nxt >= 0, values[np.maximum(nxt, 0)], 0.0)
        values[t * block:(t + 1) * block] = np.max(reward + gamma * v_next, axis=1)
    return values


@dataclass(frozen=True, slots=True, kw_only=True)
class ExactSolution:
    """The exact optimum of a map: value, optimal route and its actions."""

    reward: float
    cells: tuple[Cell, ...]
    actions: tuple[int, ...]
    values: npt.NDArray[np.float64]


def optimum(mdp: PatrolMDP, gamma: float = 1.0) -> ExactSolution:
    """Exact optimal reward and one optimal route (ties broken by action order)."""
    values = solve_exact(mdp, gamma)
    cells, total, actions = mdp.rollout(values, gamma=gamma, greedy="q")
    return ExactSolution(reward=total, cells=tuple(cells), actions=tuple(actions), values=values)
