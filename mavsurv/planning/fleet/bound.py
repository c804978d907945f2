"""A lower bound on the fleet-wide worst weighted time lag of *any* fleet plan (the work-rate bound).

Claim: with ``V = drones + spares`` vehicles, endurance ``E``, ground time ``swap_s`` between
sorties, leg times ``c`` (hold at the destination included), a hold at every pass, and
``c_i = min(min_{j != i} c_ij, b_i)`` (``b_i``: a hold on target ``i``, then to the nearest
take-off pad, :mod:`.pads`), every plan's
worst weighted lag ``W`` satisfies

    sum_i c_i w_i / (W + c_i w_i) <= C,   C = V (E - o) / (E + swap_s),

where ``o`` is the quickest take-off leg from any pad to any target (the obstacle-free king-move
distance at cruise speed, which no legal path beats).  :func:`fleet_lower_bound` returns the smallest
``W`` that satisfies it (bisection; the left side falls as ``W`` grows).

Proof.  A *visit* of a vehicle to target ``i`` runs from its arrival on ``i``'s cell from
elsewhere to its arrival anywhere else (another target, or base); it may hover or hop off and
back in between.  Its time is at least its stay ``d`` on ``i`` and at least ``hold_s`` plus a
leg to another target or to base, i.e. ``>= max(c_i, d)``, and one vehicle's visits do not
overlap.  Over a long time ``Θ``, let ``D_i`` be the time some vehicle is on a visit to
``i``; the rest is cut into unwatched stretches, each inside one interval between two passes,
so ``<= L_i`` long, and there are at most ``n_i + 1`` of them for ``n_i`` visits: ``n_i >=
(Θ - D_i) / L_i - 1``.  So the visits to ``i`` take at least ``max(c_i n_i, D_i) >= Θ c_i /
(L_i + c_i) - c_i`` (the smallest over ``D_i``).  Every vehicle is airborne at most ``E / (E
+ swap_s)`` of the time (a sortie of ``d <= E`` is followed by ``>= swap_s`` on the ground) and
spends ``>= o`` of each sortie before its first visit, so all visits take at most ``C Θ``
(plus ``O(1)``).  With ``L_i <= W / w_i`` and ``Θ`` unbounded the claim follows.  It holds for
every plan, not only this planner's partitions and loops; it is tested against brute force on
small fleets.
"""

from __future__ import annotations

import math

import numpy as np

from mavsurv.planning.fleet.costs import FleetCosts
from mavsurv.survey.fleet_spec import FleetSpec


def _octile(dr: int, dc: int) -> float:
    """King-move distance in cells without obstacles: a lower bound on any legal path."""
    return float(max(dr, dc) - min(dr, dc) + math.sqrt(2.0) * min(dr, dc))


BOUND_SOURCE = "work-rate bound: weighted visit costs over the fleet's airborne time"


def fleet_lower_bound(costs: FleetCosts, spec: FleetSpec) -> float:
    """The work-rate bound of the module text (seconds of weighted lag)."""
    k = costs.n_targets
    off = costs.cost + np.diag(np.full(k, np.inf))
    back_min = costs.back_min_s if costs.back_min_s is not None else costs.back_s
    back = np.array([float(back_min[c]) for c in costs.graph.terminals[:k]])  # to the nearest pad
    cw = np.minimum(off.min(axis=1), back) * costs.weights
    size = costs.survey_map.grid.cell_size_m
    cells = min(_octile(abs(t.cell[0] - br), abs(t.cell[1] - bc))
                for br, bc in (costs.pads or (costs.base,)) for t in costs.survey_map.targets)
    o = cells * size / costs.speed_m_s
    e = spec.endurance_s
    cap = spec.vehicles * max(0.0, e - o) / (e + spec.swap_s)
    if cap <= 0:
        return 0.0

    def load(w: float) -> float:
        return float(np.sum(cw / (w + cw)))

    if load(0.0) <= cap:
        return 0.0
    lo, hi = 0.0, float(cw.sum()) / cap + float(cw.max())
    while load(hi) > cap:  # pragma: no cover - the start already satisfies it
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if load(mid) <= cap:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-12 * hi:
            break
    return lo
