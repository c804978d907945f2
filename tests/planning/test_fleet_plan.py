"""Fleet plans: every target covered, every sortie within the endurance, the vehicles' turn
works, and the schedule flown cell by cell (simulated here, independently of the planner's
cycle arithmetic) leaves no target unwatched longer than the plan says."""

from __future__ import annotations

import math
from collections import defaultdict

import pytest

from mavsurv.planning.fleet.plan import plan_fleet
from mavsurv.planning.fleet.records import FleetPlan
from mavsurv.planning.patrol.graph import MoveGraph, move_length_m
from mavsurv.survey.fleet_spec import CLIMB_M_S, DESCEND_M_S, FleetSpec
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.survey_map import SurveyMap

SPEED, HOLD = 5.0, 5.0


def _leg_time(smap: SurveyMap, cells: tuple[tuple[int, int], ...]) -> float:
    """Time to fly ``cells`` (first to last) with a hold at every target cell arrived on after the first."""
    targets = set(smap.target_cells)
    t = 0.0
    for a, b in zip(cells, cells[1:], strict=False):
        t += move_length_m(a, b, smap.grid.cell_size_m) / SPEED + (HOLD if b in targets else 0.0)
    return t


def _vertical_s(smap: SurveyMap, spec: FleetSpec) -> tuple[float, float]:
    """Climb and descent of a sortie, timed at the fleet's top layer (every vehicle's sortie is timed so)."""
    top_m = spec.altitude_m(spec.vehicles, smap.altitude_m)
    return top_m / CLIMB_M_S, top_m / DESCEND_M_S


def simulate_passes(smap: SurveyMap, plan: FleetPlan, periods: int) -> dict[str, list[float]]:
    """Arrival times of each target's own slot vehicle over ``periods`` repeats of the schedule."""
    targets = set(smap.target_cells)
    name_of = {t.cell: t.name for t in smap.targets}
    size = smap.grid.cell_size_m
    passes: dict[str, list[float]] = defaultdict(list)
    for rep in range(periods):
        for s in plan.sorties:
            d = plan.drones[s.slot - 1]
            own = set(d.targets)
            loop = d.loop[:-1]
            t = s.join_s + rep * plan.schedule_period_s
            end = s.leave_s + rep * plan.schedule_period_s
            q = s.join_index
            while t < end - 1e-9:
                cell = loop[q % len(loop)]
                if name_of.get(cell) in own:
                    passes[name_of[cell]].append(t)
                if cell in targets:
                    t += HOLD
                t += move_length_m(cell, loop[(q + 1) % len(loop)], size) / SPEED
                q += 1
            assert q % len(loop) == s.leave_index % len(loop)  # whole laps: it leaves where it joined
            if name_of.get(loop[q % len(loop)]) in own:  # it arrives there once more, and holds, to leave
                passes[name_of[loop[q % len(loop)]]].append(t)
            assert t == pytest.approx(end)
    return passes


def check_plan(smap: SurveyMap, plan: FleetPlan) -> None:
    spec = plan.spec
    # every target on exactly one slot's loop
    names = [n for d in plan.drones for n in d.targets]
    assert sorted(names) == sorted(t.name for t in smap.targets)
    for d in plan.drones:
        cells = set(d.loop)
        assert all(smap.targets[[t.name for t in smap.targets].index(n)].cell in cells for n in d.targets)
    # sorties: within the endurance; legs to and from base as long as the fastest legal path
    graph = MoveGraph.build(smap, hold_m=HOLD * SPEED)
    g = smap.grid
    climb_s, descend_s = _vertical_s(smap, spec)
    assert len(plan.pads) == spec.vehicles and len(set(plan.pads)) == spec.vehicles  # one pad each
    for s in plan.sorties:
        assert s.duration_s <= spec.endurance_s + 1e-9
        join = plan.drones[s.slot - 1].loop[s.join_index]
        leave = plan.drones[s.slot - 1].loop[s.leave_index]
        # legs are timed from the farthest pad (costs.py): every vehicle's own legs fit them
        outs, backs = [], []
        for pad in plan.pads:
            legs = graph.paths([(g.index(pad), g.index(join)), (g.index(leave), g.index(pad))])
            outs.append(_leg_time(smap, legs[(g.index(pad), g.index(join))])
                        - (HOLD if join in smap.target_cells else 0.0))
            backs.append(_leg_time(smap, legs[(g.index(leave), g.index(pad))])
                         + (HOLD if leave in smap.target_cells else 0.0))  # it holds on arriving there to leave
        # take-off leg plus climb; more where the take-off moved earlier, clear of the flight's take-off
        # hold (tracks.py; tests/planning/test_fleet_pads_clearance.py): it holds at its join
        assert s.join_s - s.takeoff_s >= climb_s + max(outs) - 1e-6
        assert s.land_s - s.leave_s == pytest.approx(max(backs) + descend_s)
    # each vehicle: one sortie at a time, and swap_s on the ground between two (across the period's wrap)
    by_vehicle: dict[int, list[tuple[float, float]]] = defaultdict(list)
    for rep in range(2):
        for s in plan.sorties:
            by_vehicle[s.sysid].append((s.takeoff_s + rep * plan.schedule_period_s,
                                        s.land_s + rep * plan.schedule_period_s))
    for spans in by_vehicle.values():
        spans.sort()
        for (_a, land), (take, _b) in zip(spans, spans[1:], strict=False):
            assert take >= land + spec.swap_s - 1e-6
    # the flown passes, simulated cell by cell: the worst gap in steady state is the plan's lag
    periods = 4
    passes = simulate_passes(smap, plan, periods)
    worst = 0.0
    for t in smap.targets:
        ts = sorted(passes[t.name])
        window = [b - a for a, b in zip(ts, ts[1:], strict=False) if b > plan.schedule_period_s]
        assert window, t.name
        lag = max(window)
        assert lag == pytest.approx(plan.time_lags_s[t.name], rel=1e-9, abs=1e-6), t.name
        # and nothing longer before the first pass of the last period either
        assert periods * plan.schedule_period_s - ts[-1] <= plan.time_lags_s[t.name] + plan.schedule_period_s
        worst = max(worst, t.weight * lag)
    assert worst == pytest.approx(plan.worst_weighted_time_lag_s)
    assert plan.lower_bound <= plan.worst_weighted_time_lag_s
    doc = plan.to_dict()
    assert FleetPlan.from_dict(doc).to_dict() == doc


@pytest.mark.parametrize(("seed", "drones", "spares", "swap_s", "weighted"), [
    (1, 2, 0, 60.0, False),
    (2, 2, 1, 60.0, True),
    (3, 3, 1, 120.0, False),
    (4, 3, 0, 0.0, True),
    (5, 2, 2, 30.0, True),
    (6, 2, 1, 900.0, False),  # one spare, long swaps: not enough vehicles ready, the loops wait
])
def test_schedule_invariants_hold_when_flown(seed: int, drones: int, spares: int, swap_s: float,
                                             weighted: bool) -> None:
    smap = random_patrol_map(seed, rows=20, cols=20, n_targets=9, n_blocks=3, max_block=4,
                             objective="patrol" if weighted else "tour", weighted=weighted)
    spec = FleetSpec(drones=drones, endurance_s=600.0, swap_s=swap_s, spares=spares)
    plan = plan_fleet(smap, spec, seed=seed, speed_m_s=SPEED, hold_s=HOLD, method="learner")
    check_plan(smap, plan)
    assert plan.solver in plan.stats["solvers"]
    if swap_s > spec.endurance_s:  # a vehicle is on the ground longer than it flies: each loop waits for one
        assert max(plan.time_lags_s.values()) > 2 * max(d.loop_time_s for d in plan.drones)
    assert plan.worst_weighted_time_lag_s == pytest.approx(min(
        v["value_s"] for v in plan.stats["solvers"].values() if v["value_s"] is not None), rel=0.25)


def test_without_spares_the_wait_counts_and_spares_remove_it() -> None:
    smap = random_patrol_map(7, rows=20, cols=20, n_targets=8, n_blocks=2, objective="tour")
    spec0 = FleetSpec(drones=2, endurance_s=900.0, swap_s=120.0, spares=0)
    spec2 = FleetSpec(drones=2, endurance_s=900.0, swap_s=120.0, spares=2)
    p0 = plan_fleet(smap, spec0, speed_m_s=SPEED, hold_s=HOLD, method="split")
    p2 = plan_fleet(smap, spec2, speed_m_s=SPEED, hold_s=HOLD, method="split")
    assert [d.targets for d in p0.drones] == [d.targets for d in p2.drones]
    # with two spares a vehicle is ready at each handover: a target waits its lap, plus at most the
    # pause that keeps the slot in step with the other slot's laps (shorter than its own lap)
    for d in p2.drones:
        for name in d.targets:
            assert d.loop_time_s - 1e-9 <= p2.time_lags_s[name] < 2 * d.loop_time_s
    # without spares each handover leaves the loop for return + swap + out: longer than the swap alone
    assert max(p0.time_lags_s.values()) > max(p2.time_lags_s.values()) + 120.0
    check_plan(smap, p0)
    check_plan(smap, p2)


def test_same_seed_same_plan() -> None:
    smap = random_patrol_map(11, rows=20, cols=20, n_targets=10, objective="patrol", weighted=True)
    spec = FleetSpec(drones=3, endurance_s=600.0, swap_s=60.0, spares=1)
    a = plan_fleet(smap, spec, seed=4, method="learner").to_dict()
    b = plan_fleet(smap, spec, seed=4, method="learner").to_dict()
    for doc in (a, b):
        doc["stats"] = {k: v for k, v in doc["stats"].items() if k not in ("plan_time_s", "solvers")}
    assert a == b
    assert math.isfinite(a["worst_weighted_time_lag_s"])


def test_sortie_cells_take_as_long_as_the_sortie() -> None:
    from mavsurv.planning.fleet.sortie_path import sortie_cells

    smap = random_patrol_map(3, rows=20, cols=20, n_targets=8, n_blocks=3, objective="tour")
    plan = plan_fleet(smap, FleetSpec(drones=2, endurance_s=700.0, swap_s=30.0, spares=1), method="split")
    climb_s, descend_s = _vertical_s(smap, plan.spec)
    for s in plan.sorties:
        cells, (i0, i1) = sortie_cells(smap, plan, s)
        assert cells[0] == cells[-1] == plan.pad_of(s.sysid)  # from and to its vehicle's own pad
        assert cells[i0] == cells[i1] == plan.drones[s.slot - 1].loop[s.join_index]
        hold_first = HOLD if cells[0] in smap.target_cells else 0.0
        # the legs are timed from the farthest pad: a nearer pad's vehicle holds at its join for the difference
        assert climb_s + hold_first + _leg_time(smap, cells) + descend_s <= s.duration_s + 1e-6
        assert _leg_time(smap, cells[i0:i1 + 1]) == pytest.approx(s.leave_s - s.join_s)
