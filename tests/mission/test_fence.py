"""Geofence: inclusion polygon around the grid with margin, one exclusion outline per no-fly region."""

from __future__ import annotations

import math

import pytest

from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.fence import fence_items, fence_polygons, no_fly_regions, region_outlines, split_polygons
from mavsurv.mission.items import MavCmd, MavFrame, MissionType


def _dist_m(grid, a, b):
    ea, na = grid.latlon_to_enu(*a)
    eb, nb = grid.latlon_to_enu(*b)
    return math.hypot(ea - eb, na - nb)


def test_outline_shapes():
    assert region_outlines([(5, 5)]) == [[(5, 5), (5, 6), (6, 6), (6, 5)]]
    # L of three cells -> 6 corners; a 2x3 block -> 4 corners (collinear corners dropped)
    assert len(region_outlines([(0, 0), (0, 1), (1, 0)])[0]) == 6
    assert region_outlines([(r, c) for r in range(2) for c in range(3)]) == [[(0, 0), (0, 3), (2, 3), (2, 0)]]
    # a ring around a free cell cannot be one simple polygon: fenced cell by cell, the hole stays free
    ring = [(r, c) for r in range(3) for c in range(3) if (r, c) != (1, 1)]
    outs = region_outlines(ring)
    assert len(outs) == 8 and all(len(o) == 4 for o in outs)
    assert [(1, 1), (1, 2), (2, 2), (2, 1)] not in outs


def test_regions_are_edge_connected():
    assert no_fly_regions([(1, 3), (2, 4)]) == [[(1, 3)], [(2, 4)]]  # corner contact = two regions
    assert no_fly_regions([(2, 2), (2, 3), (3, 3), (1, 4)]) == [[(1, 4)], [(2, 2), (2, 3), (3, 3)]]


def test_fence_on_a_rotated_grid(maps):
    smap = maps["rotated-nofly"]
    g = smap.grid
    inclusion, exclusions = fence_polygons(smap, margin_m=15.0)
    assert len(inclusion) == 4 and len(exclusions) == 2
    # inclusion corners: one cell (15 m) beyond the outer cell edges, following the 30 deg rotation
    r, c = g.latlon_to_grid(*inclusion[0])
    assert (r, c) == pytest.approx((-1.5, -1.5), abs=1e-6)
    side_m = _dist_m(g, inclusion[0], inclusion[1])
    assert side_m == pytest.approx((g.rows + 2) * g.cell_size_m, abs=1e-3)
    # the single no-fly cell is its own 4 corners grown by the map's 2 m margin, the L region a hexagon
    assert sorted(len(p) for p in exclusions) == [4, 6]
    square = next(p for p in exclusions if len(p) == 4)
    corners = sorted(tuple(round(v, 6) for v in g.latlon_to_grid(*p)) for p in square)
    m = round(smap.no_fly_margin_m / g.cell_size_m, 6)
    assert m > 0
    assert corners == [(round(a, 6), round(b, 6)) for a, b in
                       [(0.5 - m, 3.5 - m), (0.5 - m, 4.5 + m), (1.5 + m, 3.5 - m), (1.5 + m, 4.5 + m)]]
    # every route cell centre lies outside every exclusion polygon and inside the inclusion polygon
    for cell in g.cells():
        if cell in smap.no_fly:
            continue
        pt = g.cell_to_latlon(cell)
        assert _inside(pt, inclusion)
        assert not any(_inside(pt, p) for p in exclusions), cell
    for cell in smap.no_fly:
        assert any(_inside(g.cell_to_latlon(cell), p) for p in exclusions)


def _inside(pt, poly):
    """Ray casting in lat/lon (fine at this scale)."""
    y, x = pt
    inside = False
    for (y1, x1), (y2, x2) in zip(poly, poly[1:] + poly[:1]):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def test_fence_items(maps):
    smap = maps["rotated-nofly"]
    items = fence_items(smap, 15.0)
    assert [it.seq for it in items] == list(range(14))
    assert all(it.mission_type == MissionType.FENCE and it.frame == MavFrame.GLOBAL_INT for it in items)
    shapes = split_polygons(items)
    assert [(cmd, len(g)) for cmd, g in shapes] == [
        (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, 4),
        (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 4),
        (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 6),
    ]
    assert all(it.param1 == len(g) for _, g in shapes for it in g)
    mission = build_mission(build_route(smap), MissionOptions(fence_margin_m=15.0))
    assert mission.fence == items


def build_route(smap):
    from mavsurv.planning.route import Route

    return Route(survey_map=smap, cells=(smap.start, (1, 0)))


def test_default_inclusion_margin_is_the_no_fly_margin(paper_route):
    m = build_mission(paper_route)
    smap = paper_route.survey_map
    g = smap.grid
    k = smap.no_fly_margin_m / g.cell_size_m
    corners = [g.latlon_to_grid(it.lat_deg, it.lon_deg) for it in m.fence]
    assert corners[0] == pytest.approx((-0.5 - k, -0.5 - k), abs=1e-3)  # degE7 = 1.1 cm
    assert corners[2] == pytest.approx((g.rows - 0.5 + k, g.cols - 0.5 + k), abs=1e-3)


def test_exclusions_are_the_cells_grown_by_the_margin(maps):
    """The union of the exclusion polygons equals the union of the no-fly cells each grown by the margin."""
    from shapely.geometry import Polygon, box
    from shapely.ops import unary_union

    for name in ("rotated-nofly", "nofly-6x6", "harbour-8x8", "diagonal-gap"):
        smap = maps[name]
        g = smap.grid
        _inc, exclusions = fence_polygons(smap)
        polys = [Polygon([g.latlon_to_grid(*v) for v in p]) for p in exclusions]
        assert all(p.is_valid for p in polys)
        k = smap.no_fly_margin_m / g.cell_size_m
        grown = unary_union([box(r - 0.5 - k, c - 0.5 - k, r + 0.5 + k, c + 0.5 + k) for r, c in smap.no_fly])
        assert unary_union(polys).symmetric_difference(grown).area < 1e-9, name
