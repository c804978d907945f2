"""Leg times of a fleet map, and one slot's loop: its visit sequence, cells and relief timing.

Times are seconds at ``speed_m_s`` on the legal-move graph with a hold of ``hold_s`` on every
move *into* a target cell (:class:`~mavsurv.planning.patrol.graph.MoveGraph` with ``hold_m =
hold_s * speed_m_s``): a mission hovers at every target cell it passes, whichever slot the
target belongs to, and the legs to and from base are costed the same way.  A slot's time lags
count the passes of its own vehicle over its own targets on its loop only; a pass by another
vehicle (crossing on its loop or on a leg to base) only shortens a lag, so the plan's lags
are never below what is flown.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import dijkstra

from mavsurv.planning.fleet.relief import SlotTiming
from mavsurv.planning.patrol.baselines import lkh_tour
from mavsurv.planning.patrol.graph import MoveGraph, move_length_m
from mavsurv.planning.patrol.loop import sequence_cells
from mavsurv.survey.fleet_spec import CLIMB_M_S, DESCEND_M_S
from mavsurv.survey.grid import Cell, move_allowed
from mavsurv.survey.survey_map import SurveyMap

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class FleetCosts:
    """Leg times between the targets and base of one map at one speed and hold.

    Attributes:
        survey_map: the map (with ``start`` moved to base, so the graph's terminals end with it).
        base: the base cell.
        speed_m_s, hold_s: the clock.
        graph: the legal-move graph with holds.
        cost: ``K x K`` leg times between targets (hold at the destination included).
        out_s: per cell index, take-off at a pad to arrival at the cell (its own hold excluded; the
            climb to the fleet's top layer, ``climb_s``, included), the longest over the pads.
        back_s: per cell index, arrival at the cell to landing at a pad (its own hold included: the
            vehicle leaving a loop passes its handover cell once more; the descent, ``descend_s``,
            included), the longest over the pads.
        climb_s, descend_s: the vertical part of every sortie at the fleet's top layer: every vehicle's
            sortie is timed as the highest one's, so none outlasts its battery (a lower one holds at its
            join point for the difference).
        weights: target weights.
        pads: the vehicles' take-off and landing pads, system id 1 first (:mod:`.pads`; ``(base,)``
            when built without them).  Every sortie is timed from the farthest pad, so each
            vehicle's own legs are no longer (it holds at its join for the difference).
    """

    survey_map: SurveyMap
    base: Cell
    speed_m_s: float
    hold_s: float
    graph: MoveGraph = field(repr=False)
    cost: FloatArray = field(repr=False)
    out_s: FloatArray = field(repr=False)
    back_s: FloatArray = field(repr=False)
    weights: FloatArray = field(repr=False)
    climb_s: float = 0.0
    descend_s: float = 0.0
    pads: tuple[Cell, ...] = ()
    back_min_s: FloatArray | None = field(default=None, repr=False)
    """Per cell index, like ``back_s`` but to the nearest pad (the lower bound's, :mod:`.bound`)."""

    @classmethod
    def build(cls, survey_map: SurveyMap, base: Cell, speed_m_s: float, hold_s: float,
              top_alt_m: float = 0.0, pads: tuple[Cell, ...] = ()) -> FleetCosts:
        """The leg times of ``survey_map`` with sorties from ``pads`` (default: ``base``), climbing to ``top_alt_m``."""
        smap = replace(survey_map, start=base, end=base, fleet=None)
        graph = MoveGraph.build(smap, hold_m=hold_s * speed_m_s)
        k = smap.n_targets
        cost = graph.terminal_distances()[:k, :k] / speed_m_s
        g = smap.grid
        pads = pads or (base,)
        idx = [g.index(p) for p in pads]
        out = np.atleast_2d(np.asarray(dijkstra(graph.matrix, directed=True, indices=idx),
                                       dtype=np.float64)).max(axis=0) / speed_m_s
        back_all = np.atleast_2d(np.asarray(dijkstra(graph.matrix.T.tocsr(), directed=True, indices=idx),
                                            dtype=np.float64)) / speed_m_s
        back, back_min = back_all.max(axis=0), back_all.min(axis=0)
        is_target = np.zeros(g.n_cells, dtype=bool)
        is_target[[g.index(t.cell) for t in smap.targets]] = True
        out = out - np.where(is_target, hold_s, 0.0)  # its hold is the loop's (the lap starts with it)
        held = np.where(is_target, hold_s, 0.0)
        back = back + held  # the leaving vehicle holds there before it returns
        back_min = back_min + held
        climb_s, descend_s = top_alt_m / CLIMB_M_S, top_alt_m / DESCEND_M_S
        weights = np.array([t.weight for t in smap.targets], dtype=np.float64)
        return cls(survey_map=smap, base=base, speed_m_s=speed_m_s, hold_s=hold_s, graph=graph, cost=cost,
                   out_s=out + climb_s, back_s=back + descend_s, weights=weights, climb_s=climb_s,
                   descend_s=descend_s, pads=pads, back_min_s=back_min + descend_s)

    @property
    def n_targets(self) -> int:
        """K."""
        return int(self.cost.shape[0])

    def target_out_back(self, i: int) -> tuple[float, float]:
        """Base to target ``i`` and back (s)."""
        c = self.graph.terminals[i]
        return float(self.out_s[c]), float(self.back_s[c])

    def min_return_s(self) -> FloatArray:
        """Per target, the quickest way off its cell and back (a pass every ``2 cell / speed + hold``)."""
        return np.full(self.n_targets, 2.0 * self.survey_map.grid.cell_size_m / self.speed_m_s + self.hold_s)


def slot_sequence(costs: FleetCosts, members: Sequence[int], patrol: bool) -> list[int]:
    """A visit sequence (map target indices) over ``members``: the LKH-3 tour, plus extra passes for a patrol."""
    ms = sorted(members)
    if len(ms) <= 2:
        return ms
    sub = costs.cost[np.ix_(ms, ms)]
    order = list(lkh_tour(sub).order)
    if patrol and len({float(costs.weights[i]) for i in ms}) > 1:
        from mavsurv.planning.patrol.patrol_learner import insert_passes, model_for

        model = model_for(sub, costs.weights[ms], costs.min_return_s()[ms], 0.0, 2 * len(ms))
        order = list(insert_passes(tuple(order), model))
    return [ms[i] for i in order]


def sequence_timing(costs: FleetCosts, seq: Sequence[int]) -> tuple[SlotTiming, int]:
    """The relief timing of a visit sequence with its handover at one of its targets (the search's model).

    Returns the timing and the position in ``seq`` of the handover target.  A lone target's
    loop is a hop off its cell and back (:meth:`FleetCosts.min_return_s`).
    """
    c = costs.cost
    m = len(seq)
    if m == 1:
        legs = [float(costs.min_return_s()[seq[0]])]
    else:
        legs = [float(c[seq[q], seq[(q + 1) % m]]) for q in range(m)]
    lap = sum(legs)
    starts = np.concatenate(([0.0], np.cumsum(legs)[:-1]))
    best = min(range(m), key=lambda q: (sum(costs.target_out_back(seq[q])), q))
    passes: dict[str, list[float]] = {}
    names = [t.name for t in costs.survey_map.targets]
    for q in range(m):
        passes.setdefault(names[seq[q]], []).append(float((starts[q] - starts[best]) % lap))
    out, back = costs.target_out_back(seq[best])
    return SlotTiming(lap_s=lap, out_s=out, back_s=back, passes=passes,
                      weights={names[i]: float(costs.weights[i]) for i in seq}), best


def sequence_loop(costs: FleetCosts, seq: Sequence[int]) -> tuple[Cell, ...]:
    """The cell loop (first == last) of a visit sequence; a lone target hops to a free neighbour and back."""
    smap = costs.survey_map
    if len(seq) > 1:
        return sequence_cells(costs.graph, seq)
    cell = smap.targets[seq[0]].cell
    for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        if move_allowed(smap.grid, smap.no_fly, cell, (dr, dc)):
            return (cell, (cell[0] + dr, cell[1] + dc), cell)
    raise ValueError(f"target cell {list(cell)} has no orthogonal free neighbour")  # pragma: no cover


def loop_timing(costs: FleetCosts, loop: Sequence[Cell], members: Sequence[int],
                handover: int | None = None) -> tuple[SlotTiming, int, float]:
    """The relief timing of a cell loop as flown, its handover index and its length (m).

    Walks the loop: ``hold_s`` at every target cell arrived on, cruise between cells; passes
    are counted for ``members`` only.  The handover point is loop index ``handover``, or (None)
    the loop cell with the quickest take-off leg + return leg (first such index).
    """
    smap = costs.survey_map
    g = smap.grid
    all_targets = {t.cell for t in smap.targets}
    own = {smap.targets[i].cell: smap.targets[i].name for i in members}
    n = len(loop) - 1
    best = handover if handover is not None else min(
        range(n), key=lambda q: (float(costs.out_s[g.index(loop[q])] + costs.back_s[g.index(loop[q])]), q))
    cells = [*loop[best:-1], *loop[:best], loop[best]]
    t = 0.0
    length = 0.0
    passes: dict[str, list[float]] = {name: [] for name in own.values()}
    for a, b in zip(cells, cells[1:], strict=False):
        if a in own:
            passes[own[a]].append(t)
        if a in all_targets:
            t += costs.hold_s
        step = move_length_m(a, b, g.cell_size_m)
        length += step
        t += step / costs.speed_m_s
    c0 = g.index(loop[best])
    timing = SlotTiming(lap_s=t, out_s=float(costs.out_s[c0]), back_s=float(costs.back_s[c0]), passes=passes,
                        weights={smap.targets[i].name: float(costs.weights[i]) for i in members})
    if not all(math.isfinite(x) for x in (timing.out_s, timing.back_s)):
        raise ValueError(f"loop cell {list(loop[best])} is unreachable from base")  # pragma: no cover
    return timing, best, length
