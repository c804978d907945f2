"""A sweep runs each map's own objective (issue 17): estate-50x50 is a tour map, not a route too large.

``--objectives`` given runs those objectives on every map; not given, each map's
``objective:`` field decides, and every (map, objective) is checked before a cluster starts.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from mavsurv.errors import InputError
from mavsurv.sweep.jobs import MapSource, build_grid
from mavsurv.sweep.objectives import LOOP_METHODS, ROUTE_METHODS

from .conftest import MISSIONS, TOO_BIG_MAP

MAPS = sorted(MISSIONS.glob("*.yaml"))


def _count(jobs) -> Counter[tuple[str, str]]:
    return Counter((j.map_name, j.objective) for j in jobs)


def test_each_map_runs_its_own_objective_by_default() -> None:
    srcs = [MapSource.read(p) for p in MAPS]
    own = {s.name: s.objective for s in srcs}
    assert own["estate-50x50"] == "tour" and own["harbour-patrol-12x12"] == "patrol" and own["paper-6x6"] == "route"
    jobs = build_grid(srcs, None, None, [0, 1])
    methods = {"route": ROUTE_METHODS, "tour": LOOP_METHODS, "patrol": LOOP_METHODS}
    assert _count(jobs) == Counter({(s.name, s.objective): 2 * len(methods[s.objective]) for s in srcs})
    assert {j.method for j in jobs if j.map_name == "estate-50x50"} == set(LOOP_METHODS)


def test_given_objectives_apply_to_every_map() -> None:
    paper = MapSource.read(MISSIONS / "paper-6x6.yaml")
    harbour = MapSource.read(MISSIONS / "harbour-patrol-12x12.yaml")
    jobs = build_grid([paper, harbour], ["tour"], ["exact"], [0])
    assert _count(jobs) == Counter({("paper-6x6", "tour"): 1, ("harbour-patrol-12x12", "tour"): 1})
    # a method filter keeps, per map, what its objective offers; the route-only one runs on route maps only
    jobs = build_grid([paper, harbour], None, ["exact", "scheduled"], [0])
    assert sorted((j.map_name, j.method) for j in jobs) == [
        ("harbour-patrol-12x12", "exact"), ("paper-6x6", "exact"), ("paper-6x6", "scheduled")]


def test_a_map_its_objective_cannot_plan_is_refused_before_any_job(tmp_path: Path) -> None:
    estate = MapSource.read(MISSIONS / "estate-50x50.yaml")
    with pytest.raises(InputError, match=r"estate-50x50\.yaml: field 'end': missing"):
        build_grid([estate], ["route"], None, [0])
    big = tmp_path / "too-big.yaml"
    big.write_text(TOO_BIG_MAP)
    with pytest.raises(InputError, match="over its limit"):
        build_grid([MapSource.read(MISSIONS / "paper-6x6.yaml"), MapSource.read(big)], None, ["exact"], [0])
    with pytest.raises(InputError, match="not offered by its objective tour"):
        build_grid([MapSource.read(MISSIONS / "paper-6x6.yaml"), estate], None, ["paper"], [0])


def test_a_fleet_map_is_marked_so_the_sweep_can_say_it_plans_one_drone() -> None:
    from mavsurv.sweep.jobs import MapSource

    assert MapSource.read("missions/estate-fleet-50x50.yaml").fleet
    assert not MapSource.read("missions/estate-50x50.yaml").fleet
