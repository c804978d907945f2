"""Flown tracks keep the no-fly margin: every bundled map and seeded random maps flown on the emulator.

The smallest distance of the flown track (GLOBAL_POSITION_INT, in the grid's frame) to any no-fly cell
polygon is measured with shapely and must be at least the map's ``no_fly_margin_m``.  Margins near half
a cell and acceptance radii of a whole cell make the caps bite; the last test shows the same flight
without the caps does go inside the margin, so the measurement can fail.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from shapely.geometry import LineString, box

from mavsurv.flight.fly import fly
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.items import MavCmd
from mavsurv.mission.margins import to_grid_m
from mavsurv.planning.planner import plan
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]
MAPS = [p for p in sorted((ROOT / "missions").glob("*.yaml")) + sorted((ROOT / "tests" / "mission" / "data").glob("*.yaml"))
        if SurveyMap.from_yaml(p).fleet is None]  # a fleet map's missions: tests/cli/test_fleet_plan_out.py


def track_clearance_m(smap: SurveyMap, track) -> float:
    """Smallest distance from the flown track to any no-fly cell (inf without no-fly cells)."""
    line = LineString([to_grid_m(smap, lat, lon) for _t, lat, lon, _alt in track])
    s = smap.grid.cell_size_m
    cells = [box(c * s - s / 2, r * s - s / 2, c * s + s / 2, r * s + s / 2) for r, c in smap.no_fly]
    return min((line.distance(c) for c in cells), default=float("inf"))


def _with_margin(smap: SurveyMap, frac: float) -> SurveyMap:
    return SurveyMap.from_dict({**smap.to_dict(), "no_fly_margin_m": round(smap.grid.cell_size_m * frac, 3)})


def _route(smap: SurveyMap, method: str = "exact", seed: int = 0):
    """The planned route of any objective (for tour/patrol: take-off leg, one loop, return leg)."""
    if smap.objective == "route":
        return plan(smap, method=method, seed=seed).route
    from mavsurv.planning.patrol import plan_loop

    return plan_loop(smap, method=method, seed=seed).route


def _fly(mission):
    rep = fly(mission, speedup=200.0, max_sim_s=3000.0)
    assert rep.landed
    return rep


@pytest.mark.parametrize("path", MAPS, ids=lambda p: p.stem)
def test_bundled_maps_keep_the_default_margin(path):
    smap = SurveyMap.from_yaml(path)
    rep = _fly(build_mission(_route(smap)))
    assert track_clearance_m(smap, rep.track) >= smap.no_fly_margin_m


@pytest.mark.parametrize("path", [p for p in MAPS if SurveyMap.from_yaml(p).no_fly], ids=lambda p: p.stem)
def test_bundled_maps_keep_a_wide_margin_with_capped_radii(path):
    smap = _with_margin(SurveyMap.from_yaml(path), 0.45)
    mission = build_mission(_route(smap),
                            MissionOptions(acceptance_radius_m=smap.grid.cell_size_m, speed_m_s=12.0, hold_s=0.0))
    assert mission.notes  # the radii were capped
    rep = _fly(mission)
    assert track_clearance_m(smap, rep.track) >= smap.no_fly_margin_m


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_maps_keep_the_margin(seed):
    smap = _with_margin(random_map(seed, max_no_fly=8), 0.3)
    assert smap.no_fly
    mission = build_mission(plan(smap, method="improved", seed=seed).route,
                            MissionOptions(acceptance_radius_m=15.0, speed_m_s=10.0, hold_s=1.0))
    rep = _fly(mission)
    assert track_clearance_m(smap, rep.track) >= smap.no_fly_margin_m


def test_without_the_cap_the_track_goes_inside_the_margin():
    smap = _with_margin(SurveyMap.from_yaml(ROOT / "missions" / "nofly-6x6.yaml"), 0.3)
    mission = build_mission(_route(smap),
                            MissionOptions(acceptance_radius_m=20.0, hold_s=0.0))
    uncapped = replace(mission, items=tuple(replace(it, param2=20.0) if it.command == MavCmd.NAV_WAYPOINT else it
                                            for it in mission.items))
    assert track_clearance_m(smap, _fly(uncapped).track) < smap.no_fly_margin_m
    assert track_clearance_m(smap, _fly(mission).track) >= smap.no_fly_margin_m
