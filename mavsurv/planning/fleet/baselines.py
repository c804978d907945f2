"""Classical partitions of the targets into ``N`` slots: the baselines the fleet learner is measured against.

* :func:`split_partition` — the best single-drone loop (LKH-3 tour over every target) cut
  into ``N`` arcs of equal time, each arc then closed into its own loop; every rotation of
  the cut is tried and the best (by the fleet value, relief included) kept.
* :func:`ortools_partition` — OR-Tools routing with ``N`` vehicles from base, arc costs =
  leg times, a time dimension capped at ``endurance_s`` (one lap plus its legs to and from
  base fit a battery) and ``SetGlobalSpanCostCoefficient``: the longest route is minimised
  (min-max), by guided local search until the time limit.
* :func:`pyvrp_partition` — PyVRP (hybrid genetic search) minimises the *total* time; the
  min-max is found by bisection on the routes' ``max_distance`` (the leg times), each solve
  given an equal share of the time limit.

Each returns a partition (``N`` lists of target indices); the loops are built and valued by
:mod:`.search` the same way for all of them.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np

from mavsurv.planning.fleet.costs import FleetCosts, slot_sequence

Partition = list[list[int]]
_SCALE = 1000.0  # seconds -> integer milliseconds for the routing solvers


def _arc_matrix(costs: FleetCosts) -> list[list[int]]:
    """Node 0 = base, 1..K = targets; leg times in ms (hold at a target destination included)."""
    k = costs.n_targets
    m = np.zeros((k + 1, k + 1))
    m[1:, 1:] = costs.cost
    for i in range(k):
        out, back = costs.target_out_back(i)
        m[0, i + 1] = out + costs.hold_s
        m[i + 1, 0] = back - costs.hold_s  # the hold at i is on the leg into i already
    np.fill_diagonal(m, 0.0)
    return [[int(x) for x in row] for row in np.rint(m * _SCALE).astype(np.int64)]


def fill_empty(parts: Partition, costs: FleetCosts) -> Partition:
    """Give every empty slot the target of the largest slot that is farthest from that slot's others."""
    parts = [list(p) for p in parts]
    for p in parts:
        if p:
            continue
        donor = max(parts, key=len)
        if len(donor) < 2:
            raise ValueError("more slots than targets")
        far = max(donor, key=lambda i: (sum(float(costs.cost[i, j]) for j in donor), -i))
        donor.remove(far)
        p.append(far)
    return parts


def split_partition(costs: FleetCosts, n: int, value: Callable[[Partition], float]) -> Partition:
    """The best rotation of the single loop cut into ``n`` equal-time arcs (module text)."""
    k = costs.n_targets
    seq = slot_sequence(costs, range(k), patrol=False)
    legs = [float(costs.cost[seq[q], seq[(q + 1) % k]]) for q in range(k)]
    best: Partition | None = None
    best_v = math.inf
    for r in range(k):
        order = seq[r:] + seq[:r]
        lg = legs[r:] + legs[:r]
        lap = sum(lg)
        parts: Partition = [[] for _ in range(n)]
        t = 0.0
        for q, i in enumerate(order):
            parts[min(n - 1, int(t * n / lap))].append(i)
            t += lg[q]
        parts = fill_empty(parts, costs)
        v = value(parts)
        if best is None or v < best_v - 1e-9:  # inf when a slot does not fit a battery: kept only if none does
            best, best_v = parts, v
    assert best is not None
    return best


ORTOOLS_SOLUTIONS_PER_TARGET = 50
"""Without a time limit OR-Tools stops after this many solutions per target (the same routes on any machine).

Measured on the 40-target, 3-drone maps of ``benchmarks/bench_fleet.py`` (load about 1, seeds 1-3): with 10 per
target the default plan came to 1.000, 1.027 and 1.006 × OR-Tools given 60 s in 7-15 s; with 50 to 1.000, 1.014
and 1.000 in 27-28 s.  More solutions are not better by themselves (seed 2: 870.4 s with 10, 882.5 s with 25,
846.3 s with 50, 819.0 s with 100 in 58 s): OR-Tools minimises the longest route plus the arc costs, not the
fleet's worst lag with relief, so the plan keeps whichever candidate is best by its own value."""
PYVRP_ITERATIONS = 2000
"""Without a time limit each PyVRP solve stops after this many iterations."""
SAFETY_CAP_S = 120.0
"""Wall-clock cap of a solve without a time limit (never reached on the benchmark's maps)."""


def ortools_partition(costs: FleetCosts, n: int, endurance_s: float, time_limit_s: float | None) -> Partition | None:
    """OR-Tools min-max routing (module text); None when it finds no routes within the endurance.

    ``time_limit_s`` None: a solution count (:data:`ORTOOLS_SOLUTIONS_PER_TARGET`) stops the search.
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    arcs = _arc_matrix(costs)
    manager = pywrapcp.RoutingIndexManager(len(arcs), n, 0)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(arcs)
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    routing.AddDimension(transit, 0, int(endurance_s * _SCALE), True, "time")
    routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(100)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    probe = pywrapcp.DefaultRoutingSearchParameters()
    probe.CopyFrom(params)
    probe.solution_limit = 1  # the first solution alone: where it finds none, the search would run to its limit
    probe.time_limit.seconds = max(1, math.ceil(min(SAFETY_CAP_S, 0.1 * costs.n_targets)))
    if routing.SolveWithParameters(probe) is None:
        return None
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    if time_limit_s is None:
        params.solution_limit = ORTOOLS_SOLUTIONS_PER_TARGET * costs.n_targets
        params.time_limit.seconds = int(SAFETY_CAP_S)
    else:
        params.time_limit.seconds = max(1, math.ceil(time_limit_s))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        return None
    parts: Partition = []
    for v in range(n):
        idx = sol.Value(routing.NextVar(routing.Start(v)))
        route = []
        while not routing.IsEnd(idx):
            route.append(manager.IndexToNode(idx) - 1)
            idx = sol.Value(routing.NextVar(idx))
        parts.append(route)
    return fill_empty(parts, costs)


def pyvrp_partition(costs: FleetCosts, n: int, endurance_s: float, time_limit_s: float | None,
                    seed: int, steps: int = 6) -> Partition | None:
    """PyVRP with a bisected route cap (module text); None when no cap within the endurance works.

    ``time_limit_s`` None: each solve stops after :data:`PYVRP_ITERATIONS` iterations.
    """
    from pyvrp import Model
    from pyvrp.stop import MaxIterations, MaxRuntime, MultipleCriteria

    arcs = _arc_matrix(costs)
    k = costs.n_targets
    hi = int(endurance_s * _SCALE)
    lo = max(arcs[0][i] + arcs[i][0] for i in range(1, k + 1))
    best: Partition | None = None
    stop = (MultipleCriteria([MaxIterations(PYVRP_ITERATIONS), MaxRuntime(SAFETY_CAP_S / steps)])
            if time_limit_s is None else MaxRuntime(max(0.2, time_limit_s / steps)))
    for _ in range(steps):
        cap = hi if best is None else (lo + hi) // 2
        m = Model()
        locs = [m.add_location(x=0, y=0) for _ in range(k + 1)]
        m.add_depot(locs[0])
        m.add_vehicle_type(num_available=n, max_distance=cap)
        for loc in locs[1:]:
            m.add_client(loc)
        for a, fa in enumerate(locs):
            for b, fb in enumerate(locs):
                if a != b:
                    m.add_edge(fa, fb, distance=arcs[a][b], duration=arcs[a][b])
        with warnings.catch_warnings():  # an infeasible cap makes PyVRP warn about its penalties: expected here
            warnings.simplefilter("ignore")
            res = m.solve(stop=stop, seed=seed, display=False)
        if res.is_feasible():
            best = fill_empty([[int(a.idx) for a in r if a.is_client()] for r in res.best.routes()]
                              + [[] for _ in range(n - len(res.best.routes()))], costs)
            hi = cap
        elif best is None:
            return None
        else:
            lo = cap
        if hi - lo <= 1:
            break
    return best
