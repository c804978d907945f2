"""The work-rate lower bound is below the best plan found by brute force on small fleets.

Brute force: every partition of up to 6 targets into the fleet's slots, each slot's loop the
optimal tour (Held-Karp) with its handover at each of its targets in turn, valued by the same
relief model; the bound (valid for any plan, not only these) must not exceed the best.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mavsurv.planning.fleet.bound import fleet_lower_bound
from mavsurv.planning.fleet.costs import FleetCosts
from mavsurv.planning.fleet.plan import fleet_costs, plan_fleet
from mavsurv.planning.fleet.relief import ReliefError, SlotTiming, best_cycle
from mavsurv.planning.patrol.heldkarp import held_karp
from mavsurv.survey.fleet_spec import FleetSpec
from mavsurv.survey.random_maps import random_patrol_map


def _partitions(items: list[int], n: int) -> list[list[list[int]]]:
    """Every partition of ``items`` into exactly ``n`` non-empty blocks (unordered)."""
    out = []
    for labels in itertools.product(range(n), repeat=len(items)):
        if len(set(labels)) < n or any(labels.index(k) > labels.index(k + 1) for k in range(n - 1)):
            continue  # empty block, or a relabelling of one already listed
        out.append([[i for i, lab in zip(items, labels, strict=True) if lab == k] for k in range(n)])
    return out


def _slot_options(costs: FleetCosts, members: list[int]) -> list[SlotTiming]:
    """The optimal tour of ``members`` with its handover at each member in turn."""
    if len(members) <= 2:
        seq = members
    else:
        sub = costs.cost[np.ix_(members, members)]
        seq = [members[i] for i in held_karp(sub).order]
    names = [t.name for t in costs.survey_map.targets]
    options = []
    for r in range(len(seq)):
        rot = seq[r:] + seq[:r]
        legs = ([float(costs.cost[rot[p], rot[(p + 1) % len(rot)]]) for p in range(len(rot))] if len(rot) > 1
                else [float(costs.min_return_s()[rot[0]])])
        starts = np.concatenate(([0.0], np.cumsum(legs)[:-1]))
        out, back = costs.target_out_back(rot[0])
        options.append(SlotTiming(lap_s=sum(legs), out_s=out, back_s=back,
                                  passes={names[i]: [float(starts[p])] for p, i in enumerate(rot)},
                                  weights={names[i]: float(costs.weights[i]) for i in rot}))
    return options


def brute_force(costs: FleetCosts, spec: FleetSpec) -> float:
    best = math.inf
    for parts in _partitions(list(range(costs.n_targets)), spec.drones):
        for combo in itertools.product(*(_slot_options(costs, p) for p in parts)):
            try:
                best = min(best, best_cycle(list(combo), spec).value)
            except ReliefError:
                continue
    return best


@pytest.mark.parametrize(("seed", "k", "drones", "spares", "swap_s", "endurance_s"), [
    (1, 4, 2, 0, 30.0, 400.0),
    (2, 5, 2, 1, 60.0, 300.0),
    (3, 6, 2, 0, 0.0, 500.0),
    (4, 6, 3, 1, 45.0, 400.0),
    (5, 5, 3, 0, 20.0, 250.0),
    (6, 6, 2, 2, 90.0, 350.0),
])
def test_lower_bound_below_brute_force(seed: int, k: int, drones: int, spares: int, swap_s: float,
                                       endurance_s: float) -> None:
    smap = random_patrol_map(seed, rows=12, cols=12, n_targets=k, n_blocks=2, max_block=3,
                             objective="patrol", weighted=seed % 2 == 0)
    spec = FleetSpec(drones=drones, endurance_s=endurance_s, swap_s=swap_s, spares=spares)
    costs = fleet_costs(smap, spec, 5.0, 5.0)  # as plan_fleet times it: climb and descent included
    exact = brute_force(costs, spec)
    assert math.isfinite(exact)
    bound = fleet_lower_bound(costs, spec)
    assert 0.0 < bound <= exact
    plan = plan_fleet(smap, spec, speed_m_s=5.0, hold_s=5.0, method="learner")
    # the plan's pads keep away from its loops (pads.py): its bound is the smaller of theirs and these
    assert plan.lower_bound <= bound + 1e-9
    assert bound <= plan.worst_weighted_time_lag_s


def test_bound_grows_with_weights_and_falls_with_vehicles() -> None:
    smap = random_patrol_map(9, rows=20, cols=20, n_targets=8, objective="tour")
    costs = FleetCosts.build(smap, smap.start, 5.0, 5.0)
    one = fleet_lower_bound(costs, FleetSpec(drones=1, endurance_s=900.0))
    three = fleet_lower_bound(costs, FleetSpec(drones=3, endurance_s=900.0))
    swaps = fleet_lower_bound(costs, FleetSpec(drones=3, endurance_s=900.0, swap_s=900.0))
    assert three < one
    assert swaps > three  # half the time on the ground
