"""Tie-breaking among equal-reward routes: fly the straightest one.

The paper's MDP counts actions, not metres, so a learned route may zigzag
where a path with the same number of actions between the same reward events
is shorter in the air (a diagonal move is sqrt(2) cells long, an orthogonal one
1 cell).  :func:`smooth_cells` splits a route at its reward events (the start,
each first visit of a target, any visit of the end, the last cell) and replaces
each segment of k moves from A to B by the king path of exactly k moves from
A to B that has the fewest diagonal moves (the least metric length, since the
move count is fixed) and then the fewest direction changes.  A segment path
never enters a no-fly cell, a not-yet-visited target other than B, or the end
cell before its last step, so every target is first reached, and the end
entered, at the same action index as before: the paper reward is unchanged.

Segments holding a repeated cell (an ``invalid_move="stay"`` step, where the
drone holds position) are kept as they are.

>>> from mavsurv.survey.survey_map import SurveyMap
>>> m = SurveyMap.from_dict({
...     "name": "strip", "origin": {"lat_deg": 47.4, "lon_deg": 8.5}, "cell_size_m": 10,
...     "rows": 3, "cols": 5, "altitude_m": 20, "start": [1, 0], "end": [1, 4],
...     "targets": [{"name": "t", "cell": [2, 4]}]})
>>> smooth_cells(m, ((1, 0), (2, 1), (1, 2), (2, 3), (2, 4), (1, 4)))
((1, 0), (2, 1), (2, 2), (2, 3), (2, 4), (1, 4))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise

from mavsurv.survey.grid import KING_MOVES, Cell, move_allowed
from mavsurv.survey.survey_map import SurveyMap

__all__ = [
    "cells_to_actions", "count_turns", "dedupe_stays", "length_cells", "smooth_cells", "timed_cells",
]

_NO_DIR = -1
_DIR_OF: dict[Cell, int] = {m: a for a, m in enumerate(KING_MOVES)}
# Segment cost, compared lexicographically: (diagonal moves, direction changes).
# With the move count fixed, fewer diagonals is exactly a shorter metric length,
# and integers keep the comparison exact.
_Cost = tuple[int, int]


def smooth_cells(survey_map: SurveyMap, cells: Sequence[Cell]) -> tuple[Cell, ...]:
    """The straightest route with the same reward events as ``cells``.

    Args:
        survey_map: the map the route flies over.
        cells: the route, one cell per action index (``cells[0]`` is the start); a
            cell repeated at consecutive indices is a held ("stay") step.

    Returns:
        A route of the same length whose cells at every reward event index are the
        same, whose metric length is never greater and, at equal length, whose
        number of direction changes is never greater, segment by segment.
    """
    route = tuple((int(r), int(c)) for r, c in cells)
    if len(route) < 3:
        return route
    events = _event_indices(survey_map, route)
    unvisited = set(survey_map.target_cells)
    out: list[Cell] = [route[0]]
    prev_dir = _NO_DIR
    for i, j in pairwise(events):
        seg = route[i:j + 1]
        blocked = unvisited | {survey_map.end}  # never entered before the segment's last step
        best = seg
        if not _has_stay(seg) and j - i >= 2:
            orig_cost = _path_cost(seg, prev_dir)
            found = _best_path(survey_map, seg[0], seg[-1], j - i, blocked, prev_dir)
            # Keep the original on a tie, so that a route already best is left alone.
            if found is not None and found[0] < orig_cost:
                best = found[1]
        out.extend(best[1:])
        unvisited.discard(seg[-1])
        last = _last_dir(best)
        prev_dir = last if last != _NO_DIR else prev_dir
    return tuple(out)


def _event_indices(survey_map: SurveyMap, route: tuple[Cell, ...]) -> list[int]:
    """Indices of the start, first target visits, end visits and the last cell."""
    targets = set(survey_map.target_cells)
    seen: set[Cell] = set()
    events = [0]
    for k, c in enumerate(route[1:-1], start=1):
        if (c in targets and c not in seen) or c == survey_map.end:
            events.append(k)
        if c in targets:
            seen.add(c)
    events.append(len(route) - 1)
    return events


def _has_stay(seg: Sequence[Cell]) -> bool:
    return any(a == b for a, b in pairwise(seg))


def _dir(a: Cell, b: Cell) -> int:
    return _DIR_OF.get((b[0] - a[0], b[1] - a[1]), _NO_DIR)


def _last_dir(path: Sequence[Cell]) -> int:
    for a, b in zip(reversed(path[:-1]), reversed(path[1:]), strict=False):
        if a != b:
            return _dir(a, b)
    return _NO_DIR


def _path_cost(path: Sequence[Cell], prev_dir: int) -> _Cost:
    diag = turns = 0
    d_prev = prev_dir
    for a, b in pairwise(path):
        d = _dir(a, b)
        diag += KING_MOVES[d][0] != 0 and KING_MOVES[d][1] != 0
        turns += d_prev not in (_NO_DIR, d)
        d_prev = d
    return diag, turns


def _best_path(
    survey_map: SurveyMap, a: Cell, b: Cell, k: int, blocked: set[Cell], prev_dir: int
) -> tuple[_Cost, tuple[Cell, ...]] | None:
    """Least-cost king path of exactly ``k`` moves from ``a`` to ``b``, or None.

    Forward DP over (step, cell, last direction); intermediate cells avoid the
    grid edge, no-fly cells and ``blocked``; only the last step may enter ``b``
    when ``b`` is blocked.  Ties go to the first move in ``KING_MOVES`` order.
    """
    g, no_fly = survey_map.grid, survey_map.no_fly
    layers: list[dict[tuple[Cell, int], tuple[_Cost, tuple[Cell, int] | None]]] = [
        {(a, prev_dir): ((0, 0), None)}
    ]
    for s in range(1, k + 1):
        left = k - s
        layer: dict[tuple[Cell, int], tuple[_Cost, tuple[Cell, int] | None]] = {}
        for key, (cost, _) in layers[-1].items():
            (r, c), d_in = key
            for d, (dr, dc) in enumerate(KING_MOVES):
                new = (r + dr, c + dc)
                if left == 0:
                    if new != b:
                        continue
                elif (
                    new in blocked
                    or max(abs(new[0] - b[0]), abs(new[1] - b[1])) > left  # cannot reach b in time
                ):
                    continue
                if not move_allowed(g, no_fly, (r, c), (dr, dc)):
                    continue  # off the grid, into a no-fly cell, or clipping a no-fly corner
                c2 = (cost[0] + (dr != 0 and dc != 0), cost[1] + (d_in not in (_NO_DIR, d)))
                nk = (new, d)
                if nk not in layer or c2 < layer[nk][0]:
                    layer[nk] = (c2, key)
        if not layer:
            return None
        layers.append(layer)
    end_key = min(layers[-1], key=lambda kk: layers[-1][kk][0])
    best_cost = layers[-1][end_key][0]
    path: list[Cell] = []
    node: tuple[Cell, int] | None = end_key
    for s in range(k, -1, -1):
        assert node is not None
        path.append(node[0])
        node = layers[s][node][1]
    return best_cost, tuple(reversed(path))


# -- helpers shared by the planner, the tests and the benchmark -------------------------
def timed_cells(
    survey_map: SurveyMap, actions: Sequence[int], invalid_move: str = "end"
) -> tuple[Cell, ...]:
    """The cell at every action index of an episode (held cells repeated).

    A blocked move (off the map or into a no-fly cell) ends the episode with
    ``invalid_move="end"`` and holds position with "stay"; entering the end cell
    ends it too.
    """
    g = survey_map.grid
    cells = [survey_map.start]
    for a in actions[:survey_map.horizon]:
        r, c = cells[-1]
        dr, dc = KING_MOVES[a]
        new = (r + dr, c + dc)
        if not move_allowed(g, survey_map.no_fly, (r, c), (dr, dc)):
            if invalid_move == "end":
                break
            new = (r, c)
        cells.append(new)
        if new == survey_map.end:
            break
    return tuple(cells)


def cells_to_actions(survey_map: SurveyMap, cells: Sequence[Cell]) -> tuple[int, ...]:
    """King-move action indices flying ``cells``; a repeated cell is a blocked move.

    Raises:
        ValueError: two consecutive cells are not a king move apart, or a cell is
            repeated where no move is blocked.
    """
    g = survey_map.grid
    actions: list[int] = []
    for i, (p, q) in enumerate(pairwise(cells)):
        if p == q:
            stuck = [a for a, move in enumerate(KING_MOVES) if not move_allowed(g, survey_map.no_fly, p, move)]
            if not stuck:
                raise ValueError(f"cell {i + 1} {q} repeats but no move from it is blocked.")
            actions.append(stuck[0])
            continue
        d = _dir(p, q)
        if d == _NO_DIR:
            raise ValueError(f"route cells {i} {p} and {i + 1} {q} are not a king move apart.")
        actions.append(d)
    return tuple(actions)


def dedupe_stays(cells: Sequence[Cell]) -> tuple[Cell, ...]:
    """``cells`` without held repeats (the form a :class:`~mavsurv.planning.route.Route` stores)."""
    out = list(cells[:1])
    for c in cells[1:]:
        if c != out[-1]:
            out.append(c)
    return tuple(out)


def length_cells(cells: Sequence[Cell]) -> float:
    """Flown length in cell units: 1 per orthogonal move, sqrt(2) per diagonal one."""
    n_diag = n_orth = 0
    for a, b in pairwise(cells):
        moved = (a[0] != b[0]) + (a[1] != b[1])
        n_diag += moved == 2
        n_orth += moved == 1
    return n_orth + math.sqrt(2.0) * n_diag


def count_turns(cells: Sequence[Cell]) -> int:
    """Direction changes along ``cells`` (held steps skipped)."""
    dirs = [_dir(a, b) for a, b in pairwise(cells) if a != b]
    return sum(d1 != d2 for d1, d2 in pairwise(dirs))
