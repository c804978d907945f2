"""The loop model: visit sequences over targets, their cell loops, and revisit intervals.

A **visit sequence** is a cyclic list of target indices ``s_0 … s_{m-1}`` (no two
consecutive entries equal, ``s_{m-1} → s_0`` closes it).  Its **cell loop** joins
consecutive targets by the shortest legal path of a :class:`~.graph.MoveGraph`;
the loop's first cell equals its last (issue 9, "Loop").

:func:`evaluate_loop` measures a cell loop exactly as the mission flies it,
repeated forever: it moves at ``speed_m_s`` and hovers ``hold_s`` at *every* pass
over a target cell (the mission builder puts the hold on every waypoint of a target
cell).  A pass is an arrival on the cell; the revisit intervals of a target are
the times between its consecutive passes, cyclically; its time lag is the largest.

:func:`sequence_lags` is the planners' model of a visit sequence: the passes are
the sequence's entries and leg ``i → j`` takes ``cost[i, j]`` (fastest leg, holds
included).  A cell loop may pass over a target cell *between* two entries as
well; that extra pass only splits an interval, so the model's lags are never
below :func:`evaluate_loop`'s for the same sequence.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mavsurv.planning.patrol.graph import MoveGraph, move_length_m
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap


@dataclass(frozen=True, slots=True, kw_only=True)
class LoopEvaluation:
    """What a repeated cell loop achieves.

    Args:
        length_m: flight distance of one loop.
        period_s: time of one loop at cruise speed, holds included.
        time_lags_s: target name -> its longest revisit interval (s).
        passes: target name -> passes per loop.
        worst_weighted_lag_s: ``max(weight × time lag)``, the patrol objective.
    """

    length_m: float
    period_s: float
    time_lags_s: dict[str, float]
    passes: dict[str, int]
    worst_weighted_lag_s: float

    @property
    def worst_time_lag_s(self) -> float:
        """The largest (unweighted) time lag."""
        return max(self.time_lags_s.values())


def check_loop(survey_map: SurveyMap, cells: Sequence[Cell]) -> None:
    """Raise ``ValueError`` unless ``cells`` is a closed walk of legal moves over every target."""
    from mavsurv.survey.grid import move_allowed

    if len(cells) < 2 or cells[0] != cells[-1]:
        raise ValueError("a loop's first cell must equal its last.")
    for a, b in zip(cells, cells[1:], strict=False):
        move = (b[0] - a[0], b[1] - a[1])
        if max(abs(move[0]), abs(move[1])) != 1 or not move_allowed(survey_map.grid, survey_map.no_fly, a, move):
            raise ValueError(f"loop move {list(a)} -> {list(b)} is not a legal king move.")
    missing = set(survey_map.target_cells) - set(cells)
    if missing:
        raise ValueError(f"the loop misses target cells {sorted(missing)}.")


def evaluate_loop(survey_map: SurveyMap, cells: Sequence[Cell], speed_m_s: float, hold_s: float) -> LoopEvaluation:
    """Revisit intervals of ``cells`` (first == last) flown again and again.

    Args:
        survey_map: the map (targets, weights, cell size).
        cells: the loop.
        speed_m_s: cruise speed.
        hold_s: hover at each pass over a target cell.
    """
    check_loop(survey_map, cells)
    by_cell = {t.cell: t for t in survey_map.targets}
    size = survey_map.grid.cell_size_m
    t_s = 0.0
    length = 0.0
    times: dict[str, list[float]] = {t.name: [] for t in survey_map.targets}
    for a, b in zip(cells, cells[1:], strict=False):
        tgt = by_cell.get(a)
        if tgt is not None:
            times[tgt.name].append(t_s)
            t_s += hold_s
        step = move_length_m(a, b, size)
        length += step
        t_s += step / speed_m_s
    period = t_s
    lags = {name: max(_cyclic_gaps(ts, period)) for name, ts in times.items()}
    worst = max(t.weight * lags[t.name] for t in survey_map.targets)
    return LoopEvaluation(length_m=length, period_s=period, time_lags_s=lags,
                          passes={k: len(v) for k, v in times.items()}, worst_weighted_lag_s=worst)


def _cyclic_gaps(times: list[float], period: float) -> list[float]:
    if not times:
        return [math.inf]
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    gaps.append(period - times[-1] + times[0])
    return gaps


def sequence_lags(seq: Sequence[int], cost: npt.NDArray[np.float64], n_targets: int) -> npt.NDArray[np.float64]:
    """Model time lag of every target of a cyclic visit sequence (inf for a target not in it)."""
    m = len(seq)
    t = 0.0
    first = np.full(n_targets, -1.0)
    last = np.full(n_targets, -1.0)
    lag = np.zeros(n_targets)
    for k in range(m):
        i = seq[k]
        if first[i] < 0:
            first[i] = t
        else:
            lag[i] = max(lag[i], t - last[i])
        last[i] = t
        t += float(cost[i, seq[(k + 1) % m]])
    wrap = t - last + first
    lag = np.maximum(lag, wrap)
    lag[first < 0] = math.inf
    return np.asarray(lag, dtype=np.float64)


def sequence_length(seq: Sequence[int], cost: npt.NDArray[np.float64]) -> float:
    """Cost of the cyclic sequence (the loop length for a tour)."""
    return float(sum(cost[seq[k], seq[(k + 1) % len(seq)]] for k in range(len(seq))))


def rotate_for_legs(seq: Sequence[int], dist: npt.NDArray[np.float64], start: int, end: int) -> list[int]:
    """Rotate ``seq`` to begin at the entry that makes take-off leg + return leg shortest."""
    best = min(range(len(seq)), key=lambda k: (dist[start, seq[k]] + dist[seq[k], end], k))
    return [*seq[best:], *seq[:best]]


def sequence_cells(graph: MoveGraph, seq: Sequence[int]) -> tuple[Cell, ...]:
    """The cell loop of a cyclic visit sequence (target indices), first cell == last."""
    term = graph.terminals
    legs = [(term[seq[k]], term[seq[(k + 1) % len(seq)]]) for k in range(len(seq))]
    paths = graph.paths(legs)
    cells: list[Cell] = [graph.survey_map.grid.cell(term[seq[0]])]
    for leg in legs:
        cells.extend(paths[leg][1:])
    return tuple(cells)
