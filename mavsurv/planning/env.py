"""Gymnasium environment of the patrol MDP (the paper built theirs on OpenAI gym).

``PatrolEnv`` only steps the arrays of :class:`mavsurv.planning.mdp.PatrolMDP`; the
learners in :mod:`mavsurv.planning.learners` read the same arrays directly, for speed.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mavsurv.planning.mdp import PatrolMDP, RewardParams
from mavsurv.survey.grid import KING_MOVES, move_allowed
from mavsurv.survey.survey_map import SurveyMap


class PatrolEnv(gym.Env[int, int]):
    """One surveillance drone on a survey map (Lee & Cha 2020, Sec. III-A).

    ## Description
    The drone starts at the map's start cell with no target visited and flies
    king moves until it reaches the destination, makes a blocked move, or runs
    out of the N_TS actions of the horizon.

    ## Action Space
    ``Discrete(8)``: left-up, up, right-up, right, right-down, down, left-down,
    left (``mavsurv.survey.grid.KING_MOVES``; "up" is north).

    ## Observation Space
    ``Discrete(n_states + 1)``: the state index ``(t * 2**N_T + mask) * N_P + cell``
    of :meth:`PatrolMDP.encode`, plus one absorbing index ``n_states`` returned
    with the final step of an episode.

    ## Reward
    A not-yet-visited target earns ``5.0 - actions/10``; the destination earns
    ``10 * visited - actions/10``; everything else 0, blocked moves included.

    ## Episode End
    ``terminated`` is True at the destination, on a blocked move (with
    ``invalid_move="end"``) and after N_TS actions (time is part of the state,
    so the horizon is a real terminal, not a truncation).  ``info["reason"]``
    says which.  ``truncated`` is always False.

    ## Arguments
    ``survey_map``: the map; ``rewards``: :class:`RewardParams`; ``render_mode``:
    None or "ansi" (a text picture of the grid).
    """

    metadata: dict[str, Any] = {"render_modes": ["ansi"], "render_fps": 4}  # noqa: RUF012  # as gym.Env declares it

    def __init__(self, survey_map: SurveyMap, rewards: RewardParams | None = None,
                 render_mode: str | None = None) -> None:
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode={render_mode!r} not understood.")
        self.mdp = PatrolMDP.from_map(survey_map, rewards)
        self.survey_map = survey_map
        self.render_mode = render_mode
        self.terminal_state = self.mdp.n_states
        # gymnasium types Discrete as Space[np.int64]; the ints this env uses are its members too.
        self.observation_space = spaces.Discrete(self.mdp.n_states + 1)  # type: ignore[assignment]
        self.action_space = spaces.Discrete(self.mdp.n_actions)  # type: ignore[assignment]
        self.s = self.mdp.initial_state
        self._last_reason = ""
        self._final: tuple[tuple[int, int], int] = (survey_map.start, 0)  # drone cell, mask at the end

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, dict[str, Any]]:
        """Start an episode at the start cell, no target visited, t = 0."""
        super().reset(seed=seed)
        self.s = self.mdp.initial_state
        self._last_reason = ""
        self._final = (self.survey_map.start, 0)
        return int(self.s), self._info(self.s)

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """Take one king move."""
        if self.s == self.terminal_state:
            raise RuntimeError("step() called after the episode ended; call reset() first.")
        a = int(action)
        if not 0 <= a < self.mdp.n_actions:
            raise ValueError(f"action={action!r} not understood.")
        s = self.s
        nxt, r, done = self.mdp.step(s, a)
        info: dict[str, Any]
        if done:
            cell, mask, _ = self.mdp.decode(s)
            dr, dc = KING_MOVES[a]
            new = (cell[0] + dr, cell[1] + dc)
            blocked = not move_allowed(self.survey_map.grid, self.survey_map.no_fly, cell, (dr, dc))
            target = None if blocked else self.survey_map.target_at(new)
            if target is not None:
                mask |= 1 << self.survey_map.targets.index(target)
            self._final = (cell if blocked else new, mask)
            if new == self.survey_map.end and not blocked:
                reason = "destination"
            elif blocked and self.mdp.rewards.invalid_move == "end":
                reason = "blocked"
            else:
                reason = "horizon"
            self.s = self.terminal_state
            info = {"reason": reason}
        else:
            self.s = nxt
            info = self._info(self.s)
            reason = ""
        self._last_reason = reason
        return int(self.s), r, done, False, info

    def render(self) -> str | None:
        """A text picture: S start, E end, T/t target open/visited, # no-fly, D drone."""
        if self.render_mode != "ansi":
            return None
        m = self.survey_map
        if self.s == self.terminal_state:
            drone, mask = self._final
        else:
            drone, mask, _ = self.mdp.decode(self.s)
        lines = []
        for r in range(m.grid.rows - 1, -1, -1):  # north up
            row = []
            for c in range(m.grid.cols):
                cell = (r, c)
                ch = "."
                if cell in m.no_fly:
                    ch = "#"
                elif cell == m.start:
                    ch = "S"
                elif cell == m.end:
                    ch = "E"
                for i, tc in enumerate(m.target_cells):
                    if tc == cell:
                        ch = "t" if mask >> i & 1 else "T"
                if cell == drone:
                    ch = "D"
                row.append(ch)
            lines.append("".join(row))
        return "\n".join(lines) + "\n"

    def _info(self, s: int) -> dict[str, Any]:
        cell, mask, t = self.mdp.decode(s)
        return {"cell": cell, "mask": mask, "t": t}


def episode_return(env: PatrolEnv, actions: list[int] | tuple[int, ...]) -> float:
    """Undiscounted return of an action sequence (stops at the episode end)."""
    env.reset()
    total = 0.0
    for a in actions:
        _, r, term, trunc, _ = env.step(a)
        total += r
        if term or trunc:
            break
    return float(np.float64(total))
