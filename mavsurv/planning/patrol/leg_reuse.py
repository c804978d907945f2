"""The new map's leg costs from the old plan's, with Dijkstra run only where the change can matter.

A re-plan (:mod:`.replan`) needs the shortest leg between every pair of
terminals (targets, start, end) of the new map's :class:`~.graph.MoveGraph`;
a cold plan runs one Dijkstra per terminal.  The old plan saved its matrix
(:func:`.warm.warm_record`).  A pair of terminals on the same cells in both maps
keeps its old cost unless the change touches a shortest path:

* the **changed cells** are the cells whose no-fly status differs, and (when legs
  carry holds) those that became or stopped being a target; every move whose cost
  or legality changed has an end in ``A``, the changed cells and their eight
  neighbours (a diagonal move is barred by a no-fly corner cell next to both ends);
* so a path that uses a changed move passes through ``A`` and costs at least
  ``to_A(i) + from_A(j)`` (the cheapest way from ``i`` into ``A`` and from ``A`` to
  ``j``, one multi-source Dijkstra each way, in the old and in the new graph);
* the old cost ``d(i, j)`` stands when it is *below* the old graph's ``to_A(i) +
  from_A(j)`` (no old shortest path touched ``A``: they all still exist, at the same
  cost) and *not above* the new graph's (no new path through ``A`` is shorter).

The other pairs are covered by a few whole Dijkstra rows (from their source) or
columns (on the reversed graph, to their destination), chosen greedily.  The
result equals :meth:`.graph.MoveGraph.terminal_distances` (checked by
``tests/planning/test_warm_start.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import dijkstra

from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.survey.grid import KING_MOVES, Cell
from mavsurv.survey.survey_map import SurveyMap

FloatArray = npt.NDArray[np.float64]
_RTOL = 1e-9


def changed_cells(old: SurveyMap, new: SurveyMap, hold_m: float) -> set[Cell]:
    """Cells whose no-fly status differs, and (with holds) whose target status differs."""
    cells = set(old.no_fly) ^ set(new.no_fly)
    if hold_m > 0:
        cells |= set(old.target_cells) ^ set(new.target_cells)
    return cells


def reused_distances(old_map: SurveyMap, new: MoveGraph, old_costs: FloatArray,
                     old_row: Sequence[int]) -> tuple[FloatArray, int]:
    """The new graph's terminal distances, reusing ``old_costs`` where they provably still hold.

    Args:
        old_map: the old map (same grid); its graph, with ``new``'s holds, is built only when a
            cell changed.
        new: the new map's graph.
        old_costs: the old graph's terminal distances.
        old_row: per new terminal, its row in ``old_costs`` (-1: added, or on another cell).

    Returns:
        The distance matrix and the number of Dijkstra sources run (multi-source runs count once).
    """
    if old_map.grid != new.survey_map.grid:
        raise ValueError("the old and the new map differ in grid.")
    term = np.asarray(new.terminals, dtype=np.int64)
    n = len(term)
    rows = np.asarray(old_row, dtype=np.int64)
    known = rows >= 0
    out = np.full((n, n), np.nan)
    ki = np.flatnonzero(known)
    out[np.ix_(ki, ki)] = old_costs[np.ix_(rows[ki], rows[ki])]
    ok = np.zeros((n, n), dtype=bool)
    ok[np.ix_(ki, ki)] = True
    runs = 0
    cells = changed_cells(old_map, new.survey_map, new.hold_m)
    if cells:
        old = MoveGraph.build(old_map, hold_m=new.hold_m)
        g = new.survey_map.grid
        area = sorted({g.index((r + dr, c + dc)) for (r, c) in cells for dr, dc in ((0, 0), *KING_MOVES)
                       if g.contains((r + dr, c + dc))})
        old_term = np.asarray(old.terminals, dtype=np.int64)
        bounds = []
        for graph, at in ((old, None), (new, term)):
            to_a = np.asarray(dijkstra(graph.matrix.T, directed=True, indices=area, min_only=True))
            from_a = np.asarray(dijkstra(graph.matrix, directed=True, indices=area, min_only=True))
            idx = term if at is not None else None
            bounds.append((to_a, from_a, idx))
            runs += 2
        (o_to, o_from, _), (n_to, n_from, _) = bounds
        # old-graph values at each known terminal's old cell (the same cell: it is known)
        ocell = np.zeros(n, dtype=np.int64)
        ocell[ki] = old_term[rows[ki]]
        through_old = o_to[ocell][:, None] + o_from[ocell][None, :]
        through_new = n_to[term][:, None] + n_from[term][None, :]
        d = np.where(ok, out, np.inf)
        scale = _RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(d), d, 0.0)))
        ok &= (d < through_old - scale) & (d <= through_new + scale)
    np.fill_diagonal(ok, True)
    np.fill_diagonal(out, 0.0)
    bad = ~ok
    pick_rows: list[int] = []
    pick_cols: list[int] = []
    while bad.any():  # greedy cover of the stale pairs by whole rows or columns
        r_cnt, c_cnt = bad.sum(axis=1), bad.sum(axis=0)
        r, c = int(np.argmax(r_cnt)), int(np.argmax(c_cnt))
        if r_cnt[r] >= c_cnt[c]:
            pick_rows.append(r)
            bad[r, :] = False
        else:
            pick_cols.append(c)
            bad[:, c] = False
    if pick_rows:
        res = np.atleast_2d(dijkstra(new.matrix, directed=True, indices=term[pick_rows]))
        out[pick_rows, :] = res[:, term]
    if pick_cols:
        res = np.atleast_2d(dijkstra(new.matrix.T, directed=True, indices=term[pick_cols]))
        out[:, pick_cols] = res[:, term].T
    return out, runs + len(pick_rows) + len(pick_cols)
