"""The legal-move graph of a map and shortest paths over it (scipy.sparse.csgraph).

Nodes are the grid's cells (row-major index).  Edges are the legal king moves of
:func:`mavsurv.survey.grid.move_table` (no no-fly or off-grid cell, no corner cut):
an orthogonal move costs ``cell_size_m``, a diagonal one ``√2 · cell_size_m``
(issue 9, "Moves").

With ``hold_m > 0`` every edge *into a target cell* also costs ``hold_m``: the
mission hovers ``hold_s`` at every target cell it passes, so ``hold_m = hold_s ·
speed_m_s`` turns a leg's flight time plus holds into metres.  Shortest paths in
that metric are the fastest legs of the flown mission.

Only target-to-target (and start/end-to-target) distances are kept, computed by
Dijkstra from the few sources in chunks, so memory is ``O(cells)`` per chunk and
never ``cells × 2^targets``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from mavsurv.survey.grid import KING_MOVES, Cell, move_table
from mavsurv.survey.survey_map import SurveyMap

FloatArray = npt.NDArray[np.float64]

#: Bytes of Dijkstra output (float64 distances) allowed per chunk of sources.
_CHUNK_BYTES = 64 * 2**20


@dataclass(frozen=True, slots=True, kw_only=True)
class MoveGraph:
    """The legal-move graph of a map, with its targets as terminals.

    Args:
        survey_map: the map.
        hold_m: extra cost of entering a target cell (see the module text).
        matrix: the sparse adjacency (cell index -> cell index, metres).
        terminals: cell indices of the targets (file order), then start, then end.
    """

    survey_map: SurveyMap
    hold_m: float
    matrix: csr_matrix = field(repr=False)
    terminals: tuple[int, ...]

    @classmethod
    def build(cls, survey_map: SurveyMap, hold_m: float = 0.0) -> MoveGraph:
        """The graph of ``survey_map``'s legal moves (``hold_m`` added on edges into targets)."""
        if not (math.isfinite(hold_m) and hold_m >= 0):
            raise ValueError(f"hold_m={hold_m} not understood.")
        g = survey_map.grid
        table = move_table(g, survey_map.no_fly)
        n = g.n_cells
        cost = np.array([g.cell_size_m * (math.sqrt(2.0) if dr and dc else 1.0) for dr, dc in KING_MOVES])
        src = np.repeat(np.arange(n, dtype=np.int64), len(KING_MOVES))
        dst = table.ravel()
        w = np.tile(cost, n)
        ok = dst >= 0
        src, dst, w = src[ok], dst[ok], w[ok]
        targets = [g.index(t.cell) for t in survey_map.targets]
        if hold_m > 0:
            is_target = np.zeros(n, dtype=bool)
            is_target[targets] = True
            w = w + np.where(is_target[dst], hold_m, 0.0)
        matrix = csr_matrix((w, (src, dst)), shape=(n, n))
        terminals = (*targets, g.index(survey_map.start), g.index(survey_map.end))
        return cls(survey_map=survey_map, hold_m=hold_m, matrix=matrix, terminals=terminals)

    @property
    def n_targets(self) -> int:
        """Number of targets (the first ``n_targets`` terminals)."""
        return self.survey_map.n_targets

    def terminal_distances(self) -> FloatArray:
        """Shortest-path cost between every pair of terminals, shape ``(K + 2, K + 2)``.

        Rows and columns are the targets in file order, then start, then end.
        """
        idx = np.asarray(self.terminals, dtype=np.int64)
        n = self.matrix.shape[0]
        chunk = max(1, _CHUNK_BYTES // (8 * n))
        out = np.empty((len(idx), len(idx)), dtype=np.float64)
        for lo in range(0, len(idx), chunk):
            rows = dijkstra(self.matrix, directed=True, indices=idx[lo:lo + chunk])
            out[lo:lo + chunk] = np.atleast_2d(rows)[:, idx]
        return out

    def paths(self, legs: list[tuple[int, int]]) -> dict[tuple[int, int], tuple[Cell, ...]]:
        """Cells of the shortest legal path of every ``(source, dest)`` leg (cell indices).

        Each path includes both ends; Dijkstra runs once per distinct source.
        """
        g = self.survey_map.grid
        out: dict[tuple[int, int], tuple[Cell, ...]] = {}
        sources = sorted({a for a, _ in legs})
        n = self.matrix.shape[0]
        chunk = max(1, _CHUNK_BYTES // (12 * n))
        for lo in range(0, len(sources), chunk):
            part = sources[lo:lo + chunk]
            dist, pred = dijkstra(self.matrix, directed=True, indices=part, return_predecessors=True)
            dist, pred = np.atleast_2d(dist), np.atleast_2d(pred)
            for row, a in enumerate(part):
                for a2, b in legs:
                    if a2 != a or (a, b) in out:
                        continue
                    if not math.isfinite(dist[row, b]):
                        raise ValueError(f"cell {g.cell(b)} is unreachable from {g.cell(a)}.")
                    seq = [b]
                    while seq[-1] != a:
                        seq.append(int(pred[row, seq[-1]]))
                    out[(a, b)] = tuple(g.cell(i) for i in reversed(seq))
        return out


def move_length_m(a: Cell, b: Cell, cell_size_m: float) -> float:
    """Length of one king move between neighbouring cells (orthogonal or diagonal)."""
    diagonal = a[0] != b[0] and a[1] != b[1]
    return cell_size_m * (math.sqrt(2.0) if diagonal else 1.0)
