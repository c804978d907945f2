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

from mavsurv.errors import MapError
from mavsurv.survey.grid import KING_MOVES, Cell, move_allowed, move_table
from mavsurv.survey.survey_map import SurveyMap

InvalidMove = Literal["end", "stay"]
#: Largest state space built: the arrays take ~100 bytes a state (500 MB here).
MAX_STATES = 5_000_000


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

    Build with :meth:`from_map`.  Arrays are read-only.

    Attributes:
        next_state: ``(n_states, n_actions)`` int32, -1 where the episode ends.
        reward: ``(n_states, n_actions)`` float64.
        done: ``(n_states, n_actions)`` bool, the episode ends with this action.
        initial_state: the state at the start cell, no target visited, t = 0.
    """

    survey_map: SurveyMap
    rewards: RewardParams
    n_cells: int
    n_masks: int
    horizon: int
    next_state: npt.NDArray[np.int32]
    reward: npt.NDArray[np.float64]
    done: npt.NDArray[np.bool_]
    initial_state: int

    n_actions: int = len(KING_MOVES)

    @property
    def n_states(self) -> int:
        """``N_P * 2**N_T * N_TS``."""
        return self.n_cells * self.n_masks * self.horizon

    @cached_property
    def next_state_or_terminal(self) -> npt.NDArray[np.int32]:
        """``next_state`` with every episode end mapped to ``n_states``.

        Learners keep a value table of ``n_states + 1`` entries whose last one (the
        terminal sentinel) stays 0, so ``r + γV(s')`` needs no branch.  Read-only.
        """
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
        """Build the transition and reward arrays of ``survey_map``."""
        rp = rewards or RewardParams()
        g = survey_map.grid
        n_cells, n_t = g.n_cells, survey_map.n_targets
        n_masks, horizon = 1 << n_t, survey_map.horizon
        n_states = n_cells * n_masks * horizon
        if n_states > MAX_STATES:
            # bad input, not a bug: the CLI reports it as one line, exit 2
            raise MapError(
                "targets",
                f"{n_states:,} states (cells x 2^targets x horizon = {n_cells} x {n_masks} x {horizon}) "
                f"exceed the planner's limit of {MAX_STATES:,}; use fewer targets, cells or a shorter horizon",
            )
        n_actions = len(KING_MOVES)

        # Per-cell move table: destination cell index, or -1 for an illegal move (off-grid,
        # into a no-fly cell, or a diagonal cutting a no-fly corner; see survey.grid.move_allowed).
        move = move_table(g, survey_map.no_fly)

        target_bit = np.zeros(n_cells, dtype=np.int64)  # bit of the target on each cell, 0 if none
        for i, c in enumerate(survey_map.target_cells):
            target_bit[g.index(c)] = 1 << i
        end_idx = g.index(survey_map.end)
        popcount = np.array([bin(m).count("1") for m in range(n_masks)], dtype=np.float64)

        s = np.arange(n_states, dtype=np.int64)
        pos = s % n_cells
        mask = (s // n_cells) % n_masks
        t = s // (n_cells * n_masks)

        next_state = np.full((n_states, n_actions), -1, dtype=np.int32)
        reward = np.zeros((n_states, n_actions), dtype=np.float64)
        done = np.zeros((n_states, n_actions), dtype=bool)
        t1 = t + 1
        penalty = t1 * rp.penalty_per_action
        for a in range(n_actions):
            dest = move[pos, a]
            invalid = dest < 0
            if rp.invalid_move == "stay":
                dest = np.where(invalid, pos, dest)
            safe = np.where(dest < 0, 0, dest)
            bit = target_bit[safe]
            new_target = (bit != 0) & ((mask & bit) == 0)
            mask2 = mask | bit
            at_end = safe == end_idx
            r = np.where(new_target, rp.target_reward - penalty, 0.0)
            r = r + np.where(at_end, rp.destination_reward_per_target * popcount[mask2] - penalty, 0.0)
            d = at_end | (t1 >= horizon)
            if rp.invalid_move == "end":
                r = np.where(invalid, 0.0, r)
                d = d | invalid
            nxt = (t1 * n_masks + mask2) * n_cells + safe
            next_state[:, a] = np.where(d, -1, nxt).astype(np.int32)
            reward[:, a] = r
            done[:, a] = d

        for arr in (next_state, reward, done):
            arr.flags.writeable = False
        initial = (0 * n_masks + 0) * n_cells + g.index(survey_map.start)
        return cls(
            survey_map=survey_map, rewards=rp, n_cells=n_cells, n_masks=n_masks, horizon=horizon,
            next_state=next_state, reward=reward, done=done, initial_state=int(initial),
        )

    # -- policies ------------------------------------------------------------------------
    def q_values(self, values: npt.NDArray[np.float64], state: int, gamma: float) -> npt.NDArray[np.float64]:
        """One-step look-ahead ``r(s, a) + gamma * V(s')`` for every action."""
        nxt = self.next_state[state]
        v = np.where(nxt >= 0, values[np.maximum(nxt, 0)], 0.0)
        q: npt.NDArray[np.float64] = self.reward[state] + gamma * v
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
                nxt = self.next_state[s]
                scores = np.where(nxt >= 0, values[np.maximum(nxt, 0)], 0.0)
            a = int(np.argmax(scores))
            actions.append(a)
            total += float(self.reward[s, a])
            cell, _, _ = self.decode(s)
            dr, dc = KING_MOVES[a]
            new = (cell[0] + dr, cell[1] + dc)
            if move_allowed(g, self.survey_map.no_fly, cell, (dr, dc)):
                cells.append(new)
            elif self.rewards.invalid_move == "stay":
                cells.append(cell)
            if self.done[s, a]:
                break
            s = int(self.next_state[s, a])
        return cells, total, actions

    def evaluate_actions(self, actions: list[int]) -> float:
        """Undiscounted reward of an action sequence from the initial state."""
        s, total = self.initial_state, 0.0
        for a in actions:
            total += float(self.reward[s, a])
            if self.done[s, a]:
                break
            s = int(self.next_state[s, a])
        return total


def solve_exact(mdp: PatrolMDP, gamma: float = 1.0) -> npt.NDArray[np.float64]:
    """Optimal state values by backward induction over the timestep.

    The timestep is part of the state and every action advances it, so one sweep
    from ``t = N_TS - 1`` down to 0 is exact (the paper's "brute force" optimum).

    Args:
        mdp: the MDP.
        gamma: discount; 1.0 gives the undiscounted optimum the paper reports.
    """
    values = np.zeros(mdp.n_states, dtype=np.float64)
    block = mdp.n_cells * mdp.n_masks
    for t in range(mdp.horizon - 1, -1, -1):
        sl = slice(t * block, (t + 1) * block)
        nxt = mdp.next_state[sl]
        v_next = np.where(nxt >= 0, values[np.maximum(nxt, 0)], 0.0)
        values[sl] = np.max(mdp.reward[sl] + gamma * v_next, axis=1)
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
