"""An independent check of the exact optimum: enumerate target orders, not backward induction.

``mavsurv.planning.mdp.optimum`` solves the MDP by backward induction over (cell, visited
mask, timestep).  Here the best reward is derived from the paper's reward definition alone
(Sec. IV-A, Table I, as ``mavsurv/planning/mdp.py`` states it), by a different algorithm:

* the drone takes at most ``horizon`` actions; the k-th action that enters a target not
  yet visited earns ``5.0 - k/10``; entering the destination earns ``10 * visited - k/10``
  and ends the episode; every other move earns 0 (an illegal move ends the episode with 0);
* so a route is an order of distinct targets, optionally followed by the destination,
  flown along shortest king-move paths (arriving earlier never earns less).  Legs between
  targets must not enter the destination (that would end the episode); they may pass
  other targets, which only earns more and is the value of another order;
* a route that stops short of the destination keeps its target rewards: the drone can
  always wait out the horizon by moving back and forth, or end with an illegal move.

The best value over every subset and order of the targets is the optimum.  Distances come
from breadth-first search with the corner rule (``mavsurv.survey.grid.move_allowed``);
without a cell to avoid they are ``mavsurv.survey.grid.king_distances``.  Values are kept in
integer tenths, so the comparison with the DP's float optimum is exact up to its rounding.
"""

from __future__ import annotations

import itertools
from collections import deque

from mavsurv.planning.mdp import PatrolMDP, optimum
from mavsurv.survey.grid import KING_MOVES, Cell, king_distances, move_allowed
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap


def _distances(m: SurveyMap, source: Cell, avoid: Cell | None) -> dict[Cell, int]:
    """Breadth-first king-move distances from ``source``, never entering ``avoid``."""
    dist = {source: 0}
    queue = deque([source])
    while queue:
        cur = queue.popleft()
        for move in KING_MOVES:
            nxt = (cur[0] + move[0], cur[1] + move[1])
            if nxt != avoid and nxt not in dist and move_allowed(m.grid, m.no_fly, cur, move):
                dist[nxt] = dist[cur] + 1
                queue.append(nxt)
    return dist


def best_reward_tenths(m: SurveyMap) -> int:
    """The optimum in tenths, by enumerating every subset and order of the targets."""
    targets = list(m.target_cells)
    # legs that must not end the episode early avoid the destination cell
    between = {c: _distances(m, c, avoid=m.end) for c in [m.start, *targets]}
    to_end = {c: king_distances(m.grid, c, m.no_fly).get(m.end) for c in [m.start, *targets]}
    best = 0  # visit nothing, never reach the destination: 0
    for n in range(len(targets) + 1):
        for order in itertools.permutations(targets, n):
            k, value, here, feasible = 0, 0, m.start, True
            for cell in order:
                d = between[here].get(cell)
                if d is None or k + d > m.horizon:
                    feasible = False
                    break
                k += d
                value += 50 - k          # 5.0 - k/10, in tenths
                here = cell
            if not feasible:
                continue
            best = max(best, value)      # stop short of the destination
            d_end = to_end[here]
            if d_end is not None and k + d_end <= m.horizon:
                best = max(best, value + 100 * n - (k + d_end))   # 10 * visited - k/10
    return best


def _small_maps() -> list[SurveyMap]:
    maps = []
    for seed in range(120):
        rows, cols = 3 + seed % 3, 3 + (seed // 3) % 3          # 3x3 .. 5x5
        n_targets = 1 + seed % 4                                 # 1 .. 4 targets
        horizon = (5, 7, 9, 12, 30)[seed % 5]                    # the horizon often binds
        maps.append(random_map(10_000 + seed, rows=rows, cols=cols, n_targets=n_targets,
                               max_no_fly=min(3, rows * cols - 2 - n_targets - 1), horizon=horizon))
    return maps


SMALL_MAPS = _small_maps()


def test_the_maps_cover_the_interesting_cases() -> None:
    assert len(SMALL_MAPS) >= 100
    assert {m.n_targets for m in SMALL_MAPS} == {1, 2, 3, 4}
    assert any(m.no_fly for m in SMALL_MAPS)
    # the horizon keeps some targets or the destination out of reach on some maps
    assert any(optimum(PatrolMDP.from_map(m)).cells[-1] != m.end for m in SMALL_MAPS)
    # on some maps the destination lies on every shortest path between two other cells
    assert any(
        _distances(m, a, avoid=m.end).get(b) != king_distances(m.grid, a, m.no_fly).get(b)
        for m in SMALL_MAPS for a in [m.start, *m.target_cells] for b in m.target_cells if a != b
    )


def test_enumeration_agrees_with_backward_induction_on_120_random_maps() -> None:
    for m in SMALL_MAPS:
        expected = best_reward_tenths(m)
        got = optimum(PatrolMDP.from_map(m)).reward
        assert abs(got * 10 - expected) < 1e-6, (m.name, m.horizon, got, expected / 10)


def test_enumeration_on_the_paper_map(paper_map: SurveyMap) -> None:
    assert best_reward_tenths(paper_map) == 420   # the paper's brute-force optimum, 42.0


def test_bfs_without_avoid_is_king_distances() -> None:
    m = SMALL_MAPS[7]
    assert _distances(m, m.start, avoid=None) == king_distances(m.grid, m.start, m.no_fly)
