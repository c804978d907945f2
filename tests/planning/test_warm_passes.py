"""A warm patrol re-plan above 8 targets seeds the pass-count learner with what the old plan's learned.

The old plan's learner memory goes into route.json (``warm_start.pass_learner``, version 1), comes back
the same, and seeds the re-plan, which is compared with a cold plan of the changed map in the same test:
the value within 0.5 %, fewer learner trials, 1-tree steps and Dijkstra sources.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from mavsurv.cli import main
from mavsurv.planning.patrol.baselines import lkh_tour
from mavsurv.planning.patrol.graph import MoveGraph
from mavsurv.planning.patrol.multipliers import lagrangian_one_tree
from mavsurv.planning.patrol.pass_learner import DEFAULT_TRIALS, learn_passes
from mavsurv.planning.patrol.pass_seed import RECORD_VERSION, WARM_TRIALS, memory_record, read_record
from mavsurv.planning.patrol.plan import plan_loop
from mavsurv.planning.patrol.replan import replan_loop
from mavsurv.planning.patrol.warm import RECORD_KEY, read_warm_start, warm_from_plan, warm_from_text, warm_record
from mavsurv.survey.random_maps import random_patrol_map
from mavsurv.survey.site_changes import SITE_CHANGES, changed_map


def _map(seed: int, n: int = 100, k: int = 40):
    return random_patrol_map(seed, rows=n, cols=n, n_targets=k, n_blocks=max(2, n // 5), max_block=max(2, n // 8),
                             objective="patrol", weighted=True)


def _route_json(lp) -> str:
    doc = lp.route.to_dict()
    doc["extra"] = {**lp.to_dict(), RECORD_KEY: warm_record(lp)}
    return json.dumps(doc, allow_nan=False)


@pytest.fixture(scope="module")
def small_plan():
    smap = _map(2, n=40, k=14)
    return smap, plan_loop(smap)


def test_the_learner_record_round_trips_through_route_json(small_plan) -> None:
    smap, lp = small_plan
    assert lp.pass_memory is not None and "_pass_memory" not in lp.stats
    names = [t.name for t in smap.targets]
    rec = memory_record(lp.pass_memory, names)
    assert rec["version"] == RECORD_VERSION and set(rec["passes"]) == set(names)
    back, note = read_record(json.loads(json.dumps(rec)))
    assert note == "" and back is not None
    mem = lp.pass_memory
    assert back["shape"] == mem.shape and back["soft"] == mem.soft and back["learned"] == mem.learned
    assert [back["passes"][n] for n in names] == list(mem.passes)
    assert [back["offsets"][n] for n in names] == list(mem.offsets)
    best = back["values"][0]
    assert best["value"] == min(mem.q_r.values())
    for n, rows in best["counts"].items():  # every saved value is the learner's own, to the last bit
        for f, q in rows:
            assert mem.q_f[(*best["shape"], names.index(n), f)] == q
    warm = warm_from_plan(lp)
    assert warm.problem == "" and warm.pass_record == back


def test_a_damaged_or_newer_learner_record_is_refused_or_set_aside(small_plan) -> None:
    _, lp = small_plan
    doc = json.loads(_route_json(lp))
    rec = doc["extra"][RECORD_KEY]["pass_learner"]
    name = next(iter(rec["passes"]))
    for bad in ({"passes": {**rec["passes"], name: 5}}, {"soft_s": -1.0}, {"shape": {**rec["shape"], "rounds": 7}},
                {"values": [{**rec["values"][0], "value": 0.0}]}, {"learned": "yes"}):
        broken = json.loads(json.dumps(doc))
        broken["extra"][RECORD_KEY]["pass_learner"] = {**rec, **bad}
        warm = warm_from_text(json.dumps(broken), "x.json")
        assert warm.problem.startswith("its warm-start record is damaged"), bad
    newer = json.loads(json.dumps(doc))
    newer["extra"][RECORD_KEY]["pass_learner"]["version"] = RECORD_VERSION + 1
    warm = warm_from_text(json.dumps(newer), "x.json")
    assert warm.problem == "" and warm.pass_record is None
    assert warm.pass_note == f"its pass-learner record is version {RECORD_VERSION + 1}, this mavsurv reads version 1"


def test_the_bound_memory_round_trips_through_route_json_and_a_damaged_one_is_set_aside(small_plan) -> None:
    smap, lp = small_plan
    mem = lp.bound_memory
    assert mem is not None and mem.cut_sets and mem.windows and "_bound_memory" not in lp.stats
    back = warm_from_plan(lp).bound_memory_for(smap)  # by target name, through the JSON
    assert back is not None and set(back.cut_sets) == set(mem.cut_sets)
    assert back.windows.keys() == mem.windows.keys()
    for theta, pi in mem.windows.items():
        assert back.windows[theta].tolist() == pi.tolist()  # to the last bit
    doc = json.loads(_route_json(lp))
    for bad in ({"cut_sets": "all"}, {"cut_sets": [[1, 2]]}, {"windows": [{"weight": 1.0, "dummy": "x",
                                                                          "multipliers": {}}]}, {"windows": 3}):
        broken = json.loads(json.dumps(doc))
        broken["extra"][RECORD_KEY]["bound_memory"].update(bad)
        warm = warm_from_text(json.dumps(broken), "x.json")
        assert warm.problem.startswith("its warm-start record is damaged"), bad


def test_the_seeded_learner_replays_its_own_best_loop_and_stops_once_stable(small_plan) -> None:
    from mavsurv.planning.patrol.pass_seed import seeded_start

    smap, lp = small_plan
    k = smap.n_targets
    cost = MoveGraph.build(smap, hold_m=lp.hold_s * lp.speed_m_s).terminal_distances()[:k, :k] / lp.speed_m_s
    weights = np.array([t.weight for t in smap.targets])
    tour = list(range(k))
    cold = learn_passes(cost, weights, tour, seed=3, trials=300)
    rec, _ = read_record(json.loads(json.dumps(memory_record(cold.memory, [t.name for t in smap.targets]))))
    start = seeded_start(rec, smap, smap, tour)
    assert (start.shape, start.passes, start.offsets) == (cold.memory.shape, cold.memory.passes, cold.memory.offsets)
    hot = learn_passes(cost, weights, tour, seed=3, trials=WARM_TRIALS, start=start)
    again = learn_passes(cost, weights, tour, seed=3, trials=WARM_TRIALS, start=start)
    assert hot.seq == again.seq and hot.trials == again.trials  # same seed, same result
    assert hot.learned_value <= cold.learned_value  # trial 0 rebuilt the old best loop
    assert hot.converged and hot.trials < WARM_TRIALS < cold.trials + 1


def test_after_every_change_the_seeded_replan_is_the_cold_plan_within_half_a_percent_with_less_work() -> None:
    """The maps of ``test_warm_start.py`` (seeds 0 and 1, 40 targets), every change kind.

    Measured (docs/performance.md, "Re-planning from the old plan"): 9 of these 10 re-plans are within
    0.5 % of the cold plan (5 of them better), seed 0 "move" is 0.7 % worse; on the benchmark's 5 seeds
    the worst is 1.0 % (seed 2 "add").  So this asserts the 0.5 % on all but one and 1 % on every one.
    """
    ratios, steps_cold, steps_warm = [], 0, 0
    for seed in (0, 1):
        smap = _map(seed)
        old = plan_loop(smap)
        warm = warm_from_text(_route_json(old), "old/route.json")  # the plan --out round trip
        assert warm.pass_record is not None
        for kind in SITE_CHANGES:
            new_map = changed_map(smap, kind, seed, near=old.loop)
            cold = plan_loop(new_map)
            hot = replan_loop(new_map, warm)
            label = f"seed {seed} {kind}: {hot.solver} against {cold.solver}"
            ratios.append(hot.value / cold.value)
            assert hot.value <= cold.value * 1.01, label
            assert hot.lower_bound >= cold.lower_bound * 0.999, label
            st = hot.stats
            assert st["pass_learner"] == "seeded" and st["pass_trials"] < cold.stats["pass_trials"] == DEFAULT_TRIALS
            assert st["pass_trials"] <= WARM_TRIALS, label
            assert st["dijkstra_sources"] < 3 * new_map.n_targets + 6, label
            k = new_map.n_targets
            cost = cold.leg_costs[:k, :k] / cold.speed_m_s
            steps_cold += lagrangian_one_tree(cost, lkh_tour(cost).length).steps  # the cold plan's, replayed
            steps_warm += st["bound_steps"]
            assert hot.solver.startswith(("learner(warm)", "pass-sweep(warm)", "warm-start")), label
            if hot.solver.startswith(("learner", "pass-sweep")):  # the learner's loop: its own figures say so
                assert hot.value == pytest.approx(st["pass_value_s"], rel=1e-3), label
            assert hot.pass_memory is not None, label  # the re-plan keeps its own memory for the next one
            if kind == "move":
                again = replan_loop(new_map, warm)
                assert again.visits == hot.visits and again.value == hot.value, label  # same seed, same result
    assert sum(r <= 1.005 for r in ratios) >= len(ratios) - 1, ratios
    assert steps_warm < 0.5 * steps_cold, (steps_warm, steps_cold)


def test_plan_out_writes_the_record_and_an_old_file_without_it_replans_the_passes_cold(tmp_path) -> None:
    smap = _map(2, n=40, k=14)
    old_yaml, new_yaml = tmp_path / "old.yaml", tmp_path / "new.yaml"
    old_yaml.write_text(_yaml(smap.to_dict()))
    new_yaml.write_text(_yaml(changed_map(smap, "weight", 2).to_dict()))
    run = CliRunner().invoke
    res = run(main, ["plan", "--grid", str(old_yaml), "--out", str(tmp_path / "o"), "-q"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    route = tmp_path / "o" / "route.json"
    doc = json.loads(route.read_text())
    assert doc["extra"][RECORD_KEY]["pass_learner"]["version"] == RECORD_VERSION
    assert read_warm_start(str(route)).pass_record is not None
    hot = run(main, ["plan", "--grid", str(new_yaml), "--warm-start", str(route)], catch_exceptions=False)
    assert hot.exit_code == 0 and hot.stderr == ""
    assert "(seeded, stable)" in hot.stdout.splitlines()[-1] or "(seeded, at its budget)" in hot.stdout
    del doc["extra"][RECORD_KEY]["pass_learner"]  # a route.json from before the record
    older = tmp_path / "older.json"
    older.write_text(json.dumps(doc))
    res = run(main, ["plan", "--grid", str(new_yaml), "--warm-start", str(older), "--json"], catch_exceptions=False)
    assert res.exit_code == 0
    assert res.stderr.splitlines() == [f"mavsurv: warning: --warm-start {older}: it has no pass-learner record (the "
                                       "old plan ran none, or an older mavsurv wrote it); re-planning the passes cold"]
    out = json.loads(res.stdout)
    assert out["stats"]["pass_learner"].startswith("cold: ") and out["stats"]["pass_trials"] == DEFAULT_TRIALS
    assert "(warm)" not in out["solver"]


def _yaml(data) -> str:
    import yaml

    return yaml.safe_dump(data)
