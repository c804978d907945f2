"""Re-planning from an old plan (``plan --warm-start``): the same quality as a cold plan, with less work.

After each kind of site change (a target added, moved, removed, a weight changed, a no-fly block on
the old loop) the warm re-plan is compared with a cold plan of the changed map, run in the same test.
"""

from __future__ import annotations

import numpy as np
import pytest

from mavsurv.planning.patrol.baselines import lkh_tour
from mavsurv.planning.patrol.bounds import one_tree_bound
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.leg_reuse import reused_distances
from mavsurv.planning.patrol.multipliers import lagrangian_one_tree
from mavsurv.planning.patrol.plan import plan_loop
from mavsurv.planning.patrol.replan import replan_loop
from mavsurv.planning.patrol.warm import repaired_sequence, warm_from_plan
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.site_changes import SITE_CHANGES, changed_map


def _map(seed: int, n: int, k: int, objective: str):
    return random_patrol_map(seed, rows=n, cols=n, n_targets=k, n_blocks=max(2, n // 5), max_block=max(2, n // 8),
                             objective=objective, weighted=objective == "patrol")


def _cold_sources(k: int, objective: str) -> int:
    """Dijkstra sources of a cold plan: every terminal per graph, every loop source, the two route legs."""
    return (2 * k + 4) if objective == "tour" else (3 * k + 6)


@pytest.mark.parametrize("seed", range(3))
def test_the_multiplier_1_tree_from_zero_is_the_cold_bound(seed) -> None:
    smap = _map(seed, 60, 24, "tour")
    k = smap.n_targets
    cost = MoveGraph.build(smap).terminal_distances()[:k, :k]
    upper = lkh_tour(cost).length
    got = lagrangian_one_tree(cost, upper)
    assert got.bound == one_tree_bound(cost, upper)  # one_tree_bound is this function's bound
    assert 0.99 * upper <= got.bound <= upper * (1 + 1e-12)  # below LKH-3's tour, within 1 % of it here
    # any multipliers give a valid bound; the old ones, on the same costs, need one step here
    again = lagrangian_one_tree(cost, upper, pi0=np.asarray(got.pi))
    assert again.bound <= upper * (1 + 1e-12) and again.steps < got.steps


@pytest.mark.parametrize("objective", ["tour", "patrol"])
def test_reused_leg_costs_equal_a_fresh_dijkstra_after_every_change(objective) -> None:
    smap = _map(4, 40, 14, objective)
    hold_m = 0.0 if objective == "tour" else 25.0
    old_graph = MoveGraph.build(smap, hold_m=hold_m)
    old_costs = old_graph.terminal_distances()
    old = plan_loop(smap)
    warm = warm_from_plan(old)
    for kind in SITE_CHANGES:
        new_map = changed_map(smap, kind, 4, near=old.loop)
        new_graph = MoveGraph.build(new_map, hold_m=hold_m)
        got, runs = reused_distances(smap, new_graph, old_costs, warm.old_rows(new_map))
        np.testing.assert_allclose(got, new_graph.terminal_distances(), rtol=1e-12, err_msg=kind)
        assert runs < len(new_graph.terminals), kind  # fewer Dijkstra runs than one per terminal


def test_repair_drops_removed_and_inserts_added_and_moved_targets_by_name() -> None:
    smap = _map(5, 30, 8, "tour")
    old = plan_loop(smap)
    warm = warm_from_plan(old)
    data = smap.to_dict()
    gone = data["targets"].pop(3)["name"]
    data["targets"].append({"name": "NEW", "cell": [0, 29] if (0, 29) not in smap.no_fly else [29, 0]})
    from mavsurv.survey.survey_map import SurveyMap

    new_map = SurveyMap.from_dict(data)
    k = new_map.n_targets
    cost = MoveGraph.build(new_map).terminal_distances()[:k, :k]
    rep = repaired_sequence(warm, new_map, cost, once=True)
    names = [t.name for t in new_map.targets]
    assert sorted(rep.seq) == list(range(k)) and rep.seq[0] == 0
    assert rep.dropped == (gone,) and rep.added == ("NEW",) and rep.moved == ()
    old_names = [smap.targets[i].name for i in old.visits]
    kept = [names[i] for i in rep.seq if names[i] != "NEW"]
    start = old_names.index(kept[0])
    cyc = [n for n in old_names[start:] + old_names[:start] if n != gone]
    assert kept == cyc  # the old order, the removed target left out


@pytest.mark.parametrize(("objective", "k"), [("tour", 12), ("patrol", 4)])
def test_warm_equals_cold_exactly_on_small_maps_with_fewer_dijkstra_runs(objective, k) -> None:
    smap = _map(6, 30, k, objective)
    old = plan_loop(smap)
    warm = warm_from_plan(old)
    for kind in SITE_CHANGES:
        new_map = changed_map(smap, kind, 6, near=old.loop)
        cold = plan_loop(new_map)
        hot = replan_loop(new_map, warm)
        assert hot.value == pytest.approx(cold.value, rel=1e-12), kind  # exact solvers on both sides
        assert hot.lower_bound == pytest.approx(cold.lower_bound, rel=1e-12), kind
        assert hot.optimality and cold.optimality, kind
        assert hot.stats["dijkstra_sources"] < _cold_sources(new_map.n_targets, objective), kind


@pytest.mark.parametrize("objective", ["tour"])  # a patrol's, with its learner seeded: test_warm_passes.py
def test_warm_at_40_targets_within_half_a_percent_with_less_work(objective) -> None:
    steps_cold = steps_warm = 0
    for seed in (0, 1):
        smap = _map(seed, 100, 40, objective)
        old = plan_loop(smap)
        warm = warm_from_plan(old)
        for kind in SITE_CHANGES:
            new_map = changed_map(smap, kind, seed, near=old.loop)
            cold = plan_loop(new_map)
            hot = replan_loop(new_map, warm)
            label = f"seed {seed} {kind}: {hot.solver}"
            assert hot.value <= cold.value * 1.005, label
            assert hot.lower_bound >= cold.lower_bound * 0.999, label  # the same certificate, to 0.1 %
            assert hot.gap <= cold.gap + 0.001, label
            assert hot.stats["dijkstra_sources"] < _cold_sources(new_map.n_targets, objective), label
            k = new_map.n_targets
            cost = cold.leg_costs[:k, :k] / (1.0 if objective == "tour" else cold.speed_m_s)
            steps_cold += lagrangian_one_tree(cost, lkh_tour(cost).length).steps  # the cold plan's, replayed
            steps_warm += hot.stats["bound_steps"]
            assert any(w in hot.solver for w in ("warm start", "warm-start", "re-plan", "lkh")), label
    assert steps_warm < 0.5 * steps_cold, (steps_warm, steps_cold)
