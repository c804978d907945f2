"""The cells one sortie flies: take-off leg from its vehicle's pad, whole laps of its slot's loop, return leg.

The legs are the fastest legal paths with a hold at every target cell (the metric the
planner timed them in, :mod:`.costs`), so a mission built from these cells at the plan's
speed and holds lasts ``land_s - takeoff_s``.  For the mission builders (``fleet_missions``)
and the fleet flight.
"""

from __future__ import annotations

from dataclasses import replace

from mavsurv.planning.fleet.records import FleetPlan, Sortie
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap


def sortie_laps(plan: FleetPlan, sortie: Sortie) -> int:
    """Whole laps the sortie flies on its slot's loop."""
    lap = plan.drones[sortie.slot - 1].loop_time_s
    return max(1, round((sortie.leave_s - sortie.join_s) / lap)) if lap > 0 else 1


def sortie_cells(survey_map: SurveyMap, plan: FleetPlan, sortie: Sortie) -> tuple[tuple[Cell, ...], tuple[int, int]]:
    """The sortie's cells from its vehicle's pad to it, and the (first, last) indices of its loop part in them."""
    pad = plan.pad_of(sortie.sysid)
    smap = replace(survey_map, start=pad, end=pad, fleet=None)
    graph = MoveGraph.build(smap, hold_m=plan.hold_s * plan.speed_m_s)
    g = smap.grid
    loop = plan.drones[sortie.slot - 1].loop
    ring = loop[:-1]
    join, leave = ring[sortie.join_index % len(ring)], ring[sortie.leave_index % len(ring)]
    b = g.index(pad)
    legs = graph.paths([(b, g.index(join)), (g.index(leave), b)])
    up, down = legs[(b, g.index(join))], legs[(g.index(leave), b)]
    laps = sortie_laps(plan, sortie)
    rot = ring[sortie.join_index:] + ring[:sortie.join_index]
    on_loop = [*rot * laps, rot[0]] if sortie.join_index == sortie.leave_index else [*rot * laps, join]
    cells = (*up, *on_loop[1:], *down[1:])
    first = len(up) - 1
    return cells, (first, first + len(on_loop) - 1)
