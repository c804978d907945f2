"""The sweep's parts without a cluster: grid, objectives, runner rows, batching, results store, summary."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from mavsurv.errors import InputError
from mavsurv.sweep.batching import Batcher
from mavsurv.sweep.jobs import Job, MapSource, build_grid, expand_maps, parse_seeds
from mavsurv.sweep.objectives import OBJECTIVES, ROUTE_METHODS, check_methods
from mavsurv.sweep.results import ResultsStore, to_frame
from mavsurv.sweep.runner import COLUMNS, run_batch, run_job
from mavsurv.sweep.summary import summary_markdown, write_reports

from .conftest import MISSIONS


def test_route_methods_are_the_planners() -> None:
    from mavsurv.planning.planner import METHODS

    assert ROUTE_METHODS == METHODS


def test_globs_expand_in_order_without_repeats() -> None:
    paths = expand_maps([str(MISSIONS / "paper-6x6.yaml"), str(MISSIONS / "*-6x6.yaml")])
    assert [Path(p).name for p in paths] == ["paper-6x6.yaml", "nofly-6x6.yaml"]
    with pytest.raises(InputError, match="matches no map file"):
        expand_maps([str(MISSIONS / "nothing-*.yaml")])
    with pytest.raises(InputError, match=r"nope\.yaml: no such map file"):
        expand_maps([str(MISSIONS / "nope.yaml")])


def test_seeds_and_methods_are_checked() -> None:
    assert parse_seeds(3, None) == [0, 1, 2]
    assert parse_seeds(None, "7, 3,7") == [7, 3]
    for n, lst in ((2, "1"), (0, None), (None, "1,x"), (None, "-1")):
        with pytest.raises(InputError):
            parse_seeds(n, lst)
    with pytest.raises(InputError, match="'greedy' not offered"):
        check_methods(["route"], ["greedy"])
    with pytest.raises(InputError, match="'nope' not understood"):
        check_methods(["nope"], None)
    assert check_methods(["route"], ["exact", "improved"]) == [("route", "improved"), ("route", "exact")]


def test_grid_names_maps_by_content(tmp_path: Path) -> None:
    copy = tmp_path / "same.yaml"
    copy.write_bytes((MISSIONS / "paper-6x6.yaml").read_bytes())
    srcs = [MapSource.read(MISSIONS / "paper-6x6.yaml"), MapSource.read(copy), MapSource.read(MISSIONS / "nofly-6x6.yaml")]
    jobs = build_grid(srcs, ["route"], ["improved", "exact"], [0, 1])
    assert len(jobs) == 2 * 2 * 2  # the copy has the same bytes: one map
    assert {j.map_name for j in jobs} == {"paper-6x6", "nofly-6x6"}
    assert len({j.key for j in jobs}) == len(jobs)


def test_a_row_is_what_plan_gives_for_the_same_seed() -> None:
    from mavsurv.planning.planner import plan
    from mavsurv.survey.survey_map import SurveyMap

    src = MapSource.read(MISSIONS / "nofly-6x6.yaml")
    smap = SurveyMap.from_yaml(MISSIONS / "nofly-6x6.yaml")
    for method, seed in (("improved", 3), ("scheduled", 1), ("exact", 0)):
        job = Job(map_path=src.path, map_name=src.name, map_sha256=src.sha256, objective="route",
                  method=method, seed=seed)
        row = run_job(job, src.text)
        ref = plan(smap, method=method, seed=seed).route
        assert row["error"] == ""
        assert (row["value"], row["reference"], row["iterations"]) == (ref.reward, ref.optimal_reward, ref.iterations)
        assert row["gap"] == pytest.approx(ref.gap, abs=0) if math.isfinite(ref.gap) else math.isnan(row["gap"])
        assert set(row) == set(COLUMNS)


def test_a_failing_job_is_a_row_with_its_error(too_big_map: Path) -> None:
    src = MapSource.read(too_big_map)
    good = MapSource.read(MISSIONS / "paper-6x6.yaml")
    jobs = [Job(map_path=s.path, map_name=s.name, map_sha256=s.sha256, objective="route", method="improved", seed=0)
            for s in (src, good)]
    rows = run_batch(jobs, {src.sha256: src.text, good.sha256: good.text})
    assert rows[0]["error"].startswith("MapError: ") and "over its limit" in rows[0]["error"]
    assert math.isnan(rows[0]["value"]) and rows[1]["error"] == "" and rows[1]["value"] == 42.0


def _row(group: str, wall_s: float) -> dict[str, object]:
    return {"map_sha256": group, "objective": "route", "method": "improved", "wall_s": wall_s}


def test_batches_follow_measured_cost() -> None:
    jobs = [Job(map_path="m", map_name="m", map_sha256=f"h{g}", objective="route", method="improved", seed=s)
            for g in range(2) for s in range(400)]
    b = Batcher(jobs, 2, target_s=0.5)
    assert [len(b.next_batch()) for _ in range(2)] == [1, 1]  # one probe per group
    b.observe([_row("h0", 0.002)])
    # h1 unknown counts at h0's cost: 798 x 2 ms left, a batch takes a quarter (2 workers x 2): 0.399 s
    first = b.next_batch()
    assert len(first) == 199 and {j.map_sha256 for j in first} == {"h0"}
    b.observe([_row("h1", 0.25)])
    # now h1 has by far the most compute left (399 x 0.25 s), so it goes first: 0.5 s / 0.25 s
    batch = b.next_batch()
    assert len(batch) == 2 and batch[0].map_sha256 == "h1"
    seen = first + batch
    groups = []
    while batch := b.next_batch():
        seen += batch
        groups.append(batch[0].map_sha256)
    assert len(seen) + 2 == 800 and len(set(seen)) == len(seen) and b.remaining == 0
    assert groups.index("h0") > 100  # cheap h0 waits for the tail


def test_a_slow_first_job_does_not_set_the_batch_size() -> None:
    jobs = [Job(map_path="m", map_name="m", map_sha256="h0", objective="route", method="improved", seed=s)
            for s in range(1000)]
    b = Batcher(jobs, 1, target_s=0.5)
    assert len(b.next_batch()) == 1
    b.observe([_row("h0", 0.05)])  # the probe paid the map's parsing: 50 ms
    assert len(b.next_batch()) == 10  # 0.5 s / 50 ms
    b.observe([_row("h0", 0.005)] * 10)  # the real cost: 5 ms a job
    assert b.job_seconds(("h0", "route", "improved")) == pytest.approx(0.005, rel=1e-12)  # a mean of floats
    assert len(b.next_batch()) == 100


def test_store_keeps_rows_through_a_torn_journal(tmp_path: Path) -> None:
    src = MapSource.read(MISSIONS / "paper-6x6.yaml")
    jobs = [Job(map_path=src.path, map_name=src.name, map_sha256=src.sha256, objective="route", method="exact", seed=s)
            for s in range(3)]
    rows = run_batch(jobs, {src.sha256: src.text})
    store = ResultsStore(tmp_path, flush_every_s=1e9)
    store.add(rows[:2])
    assert not (tmp_path / "results.parquet").exists()
    with open(store.journal, "a") as fh:  # a kill in the middle of a line
        fh.write(json.dumps(rows[2])[:40])
    again = ResultsStore(tmp_path)
    assert again.has_results()
    df = again.load()
    assert list(df["seed"]) == [0, 1] and again.done_keys() == {j.key for j in jobs[:2]}
    again.add([rows[1], rows[2]])  # a rerun of seed 1 does not duplicate it
    df = again.flush()
    assert list(df["seed"]) == [0, 1, 2] and not again.journal.exists()
    assert list(ResultsStore(tmp_path).load().columns) == list(COLUMNS)


def test_summary_counts_means_and_failures(tmp_path: Path, too_big_map: Path) -> None:
    srcs = [MapSource.read(MISSIONS / "paper-6x6.yaml"), MapSource.read(too_big_map)]
    # build_grid refuses the too-big map up front; its jobs are made by hand to fail on the worker
    jobs = build_grid(srcs[:1], ["route"], ["improved", "exact"], [0, 1, 2]) + [
        Job(map_path=srcs[1].path, map_name=srcs[1].name, map_sha256=srcs[1].sha256, objective="route",
            method=m, seed=s) for m in ("exact", "improved") for s in range(3)]
    df = to_frame(run_batch(jobs, {s.sha256: s.text for s in srcs}))
    md = summary_markdown(df)
    assert "12 jobs on 2 maps, 6 failed" in md
    assert "| paper-6x6 | exact | 3 | 0 | 42.00 ± 0.00 | 42.00 | 0.00 % | 100 % | 0 |" in md
    assert "| too-big | improved | 3 | 3 | - |" in md
    assert "- too-big: 6 jobs: MapError: " in md and "over its limit" in md
    paths = write_reports(df, tmp_path)
    assert [p.name for p in paths] == ["summary.md", "quality_vs_time.png", "quality_per_map.png"]
    assert all(p.stat().st_size > 1000 for p in paths[1:])
    assert OBJECTIVES["route"].gap(40.0, 42.0) == pytest.approx(2 / 42)


def test_tour_and_patrol_plug_in_when_the_patrol_planner_is_there() -> None:
    import importlib
    import importlib.util

    if importlib.util.find_spec("mavsurv.planning.patrol") is None:
        assert set(OBJECTIVES) == {"route"}
        with pytest.raises(InputError, match="'tour' not understood"):
            check_methods(["tour"], None)
        return
    from mavsurv.survey.survey_map import SurveyMap

    loops = importlib.import_module("mavsurv.planning.patrol.plan")  # by name: absent before the patrol planner
    plan_loop = loops.plan_loop
    assert {"route", "tour", "patrol"} <= set(OBJECTIVES) and OBJECTIVES["tour"].methods == loops.LOOP_METHODS
    src = MapSource.read(MISSIONS / "paper-6x6.yaml")
    job = Job(map_path=src.path, map_name=src.name, map_sha256=src.sha256, objective="tour", method="exact", seed=0)
    row = run_job(job, src.text)
    ref = plan_loop(SurveyMap.from_yaml(MISSIONS / "paper-6x6.yaml"), objective="tour", method="exact", seed=0)
    assert row["error"] == "" and row["metric"] == "loop_length_m"
    assert (row["value"], row["reference"]) == (ref.value, ref.lower_bound)
    assert row["gap"] == pytest.approx(ref.value / ref.lower_bound - 1.0) and row["gap"] >= 0
