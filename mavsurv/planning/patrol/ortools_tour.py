"""OR-Tools routing: the near-exact ``tour`` baseline beyond Held–Karp's reach.

One vehicle, depot = target 0, arc costs = the shortest legal path lengths
(rounded to millimetres: the routing solver wants integers), first solution by
``PATH_CHEAPEST_ARC``, then guided local search until ``time_limit_s`` (local
search needs a limit, see ``docs/patrol.md``).  Not a proof of optimality: the
plan reports a lower bound beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

_SCALE = 1000.0  # metres -> integer millimetres


@dataclass(frozen=True, slots=True, kw_only=True)
class OrToolsResult:
    """The tour OR-Tools found.

    Args:
        order: target indices starting with 0 (cyclic).
        length: its cost in the matrix's units.
        time_limit_s: the search budget given.
    """

    order: tuple[int, ...]
    length: float
    time_limit_s: float


def ortools_tour(cost: npt.NDArray[np.float64], time_limit_s: float = 10.0, seed: int = 0) -> OrToolsResult:
    """A short cyclic tour of the ``K × K`` matrix by OR-Tools guided local search.

    Args:
        cost: arc costs (finite, >= 0).
        time_limit_s: wall-clock budget of the local search (whole seconds, at least 1).
        seed: unused by OR-Tools' deterministic search; kept for a uniform signature.
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    del seed
    k = cost.shape[0]
    if cost.shape != (k, k) or k < 2 or not np.all(np.isfinite(cost)):
        raise ValueError("cost matrix not understood (square, finite, at least 2 targets).")
    icost = np.rint(cost * _SCALE).astype(np.int64)
    manager = pywrapcp.RoutingIndexManager(k, 1, 0)
    routing = pywrapcp.RoutingModel(manager)

    # The matrix form keeps the arc costs on the C++ side (a Python callback is ~100x slower).
    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitMatrix(icost.tolist()))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.seconds = max(1, math.ceil(time_limit_s))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        raise RuntimeError("OR-Tools found no tour.")
    order = []
    idx = routing.Start(0)
    while not routing.IsEnd(idx):
        order.append(manager.IndexToNode(idx))
        idx = sol.Value(routing.NextVar(idx))
    length = float(sum(cost[order[i], order[(i + 1) % k]] for i in range(k)))
    return OrToolsResult(order=tuple(order), length=length, time_limit_s=float(params.time_limit.seconds))
