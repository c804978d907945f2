"""No-fly margins: map field, acceptance-radius caps (the cone geometry), leg checks."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, box

from mavsurv.errors import InputError, MapError
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.items import MavCmd
from mavsurv.mission.margins import cone_radius_limit, depth_inside, grid_area, successors, to_grid_m
from mavsurv.planning.planner import plan
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

from .conftest import ROOT, tour_route


def _cells_m(smap):
    s = smap.grid.cell_size_m
    return [box(c * s - s / 2, r * s - s / 2, c * s + s / 2, r * s + s / 2) for r, c in smap.no_fly]


def _worst_cut_m(smap, mission, n_dirs: int = 180) -> float:
    """Smallest distance to a no-fly cell of any segment from a point on a waypoint's acceptance circle to
    any item flown next (the corner a vehicle may cut), over the whole mission (PX4 numbering)."""
    cells = _cells_m(smap)
    home = to_grid_m(smap, *smap.grid.cell_to_latlon(smap.start))
    worst = math.inf
    for it in mission.items:
        if it.command != MavCmd.NAV_WAYPOINT:
            continue
        p = to_grid_m(smap, it.lat_deg, it.lon_deg)
        for j in successors(mission.items, it.seq):
            nxt = mission.items[j]
            q = home if nxt.command == MavCmd.NAV_RETURN_TO_LAUNCH else to_grid_m(smap, nxt.lat_deg, nxt.lon_deg)
            for k in range(n_dirs):
                a = 2 * math.pi * k / n_dirs
                start = (p[0] + it.param2 * math.cos(a), p[1] + it.param2 * math.sin(a))
                seg = LineString([start, q]) if start != q else None
                if seg is None:
                    continue
                worst = min([worst, *(seg.distance(c) for c in cells)])
    return worst


def test_margin_field_defaults_and_bounds(maps):
    assert all(m.no_fly_margin_m == 2.0 for m in maps.values())
    data = maps["nofly-6x6"].to_dict()
    assert data["no_fly_margin_m"] == 2.0
    assert SurveyMap.from_dict({**data, "no_fly_margin_m": 9.99}).no_fly_margin_m == 9.99
    for bad in (10.0, 25.0, -1.0):
        with pytest.raises(MapError, match=r"no_fly_margin_m.*below half a cell \(10 m\)"):
            SurveyMap.from_dict({**data, "no_fly_margin_m": bad})


def test_cli_refuses_a_margin_of_half_a_cell_with_one_line(tmp_path):
    text = (ROOT / "missions" / "nofly-6x6.yaml").read_text() + "no_fly_margin_m: 10\n"
    path = tmp_path / "m.yaml"
    path.write_text(text)
    res = subprocess.run([sys.executable, "-m", "mavsurv", "check", "--grid", str(path)],
                         capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 2
    assert res.stderr == (f"mavsurv: error: {path}: field 'no_fly_margin_m': 10 m must be >= 0 and below half a "
                          "cell (10 m)\n")


@settings(max_examples=200, deadline=None, derandomize=True)
@given(px=st.floats(-30, 30), py=st.floats(-30, 30), qx=st.floats(-30, 30), qy=st.floats(-30, 30),
       w=st.floats(1, 20), h=st.floats(1, 20))
def test_cone_limit_is_tight(px, py, qx, qy, w, h):
    """At the limit radius the hull of the disc and Q just touches the box; 1 % more crosses it."""
    b = (40.0, 5.0, 40.0 + w, 5.0 + h)
    p, q = (px, py), (qx, qy)
    r = cone_radius_limit(p, q, b)
    shape = box(*b)
    if r == 0.0:
        assert LineString([p, q]).distance(shape) == 0 if p != q else True
        return

    def hull_distance(radius):
        from shapely.geometry import Point

        return Point(p).buffer(radius, 512).union(Point(q)).convex_hull.distance(shape)

    assert hull_distance(r * 0.999) > 0
    assert hull_distance(r * 1.01 + 1e-3) < 1e-3 * r + 1e-6


def test_default_radii_are_not_capped_on_bundled_maps(maps):
    for name in ("nofly-6x6", "harbour-8x8", "campus-10x10", "paper-6x6"):
        smap = maps[name]
        mission = build_mission(plan(smap, method="exact").route)
        assert mission.notes == ()
        assert _worst_cut_m(smap, mission) >= smap.no_fly_margin_m


@pytest.mark.parametrize("name", ["nofly-6x6", "harbour-8x8", "rotated-nofly", "diagonal-gap"])
def test_large_radii_are_capped_and_keep_the_margin(maps, name):
    base = maps[name]
    smap = SurveyMap.from_dict({**base.to_dict(), "no_fly_margin_m": base.grid.cell_size_m * 0.4})
    route = plan(smap, method="exact").route
    wide = MissionOptions(acceptance_radius_m=smap.grid.cell_size_m)
    mission = build_mission(route, wide)
    assert len(mission.notes) == 1 and mission.notes[0].startswith("acceptance radius capped at ")
    assert f"keeps the {smap.no_fly_margin_m:g} m no-fly margin" in mission.notes[0]
    assert _worst_cut_m(smap, mission) >= smap.no_fly_margin_m - 1e-6
    uncapped = replace(mission, items=tuple(replace(it, param2=smap.grid.cell_size_m)
                                            if it.command == MavCmd.NAV_WAYPOINT else it for it in mission.items))
    assert _worst_cut_m(smap, uncapped) < smap.no_fly_margin_m  # the cap was needed
    # every acceptance disc stays inside the grid too (the inclusion fence is the grid grown by the margin)
    area = grid_area(smap)
    assert all(it.param2 <= depth_inside(to_grid_m(smap, it.lat_deg, it.lon_deg), area)
               for it in mission.items if it.command == MavCmd.NAV_WAYPOINT)
    # ArduPilot numbering carries the same radii and the note
    ap = build_mission(route, replace(wide, autopilot="ardupilot"))
    assert [it.param2 for it in ap.items[1:]] == [it.param2 for it in mission.items] and ap.notes == mission.notes


def test_a_return_to_launch_across_no_fly_cells_is_refused(maps):
    smap = maps["rotated-nofly"]
    with pytest.raises(InputError, match=r"the straight leg from item \d+ to the return to launch passes within "
                                         r"the 2 m no-fly margin of cell \[2, [23]\]"):
        build_mission(tour_route(smap), MissionOptions(finish="rtl"))
    build_mission(tour_route(smap))  # landing at the end cell is fine


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 5000), margin_frac=st.floats(0.0, 0.49))
def test_random_maps_keep_any_margin(seed, margin_frac):
    base = random_map(seed, max_no_fly=8)
    smap = SurveyMap.from_dict({**base.to_dict(), "no_fly_margin_m": base.grid.cell_size_m * margin_frac})
    try:
        mission = build_mission(plan(smap, method="exact").route,
                                MissionOptions(acceptance_radius_m=smap.grid.cell_size_m))
    except InputError:
        return  # (only loop/RTL legs can be refused; none here)
    if smap.no_fly:
        assert _worst_cut_m(smap, mission, n_dirs=72) >= smap.no_fly_margin_m - 1e-6
