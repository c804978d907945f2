"""The fence of a map with real shapes: the area shrunk by the margin, zones grown by it, circles as circles."""

from __future__ import annotations

from pathlib import Path

import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon

from mavsurv.mission.fence import fence_items, split_polygons
from mavsurv.mission.items import MavCmd
from mavsurv.survey import SurveyMap, move_table, reachable
from mavsurv.survey.site_cells import to_grid_frame

SITE = Path(__file__).resolve().parents[2] / "missions" / "sites"


@pytest.fixture(scope="module")
def smap(hofmatt_yaml):
    return SurveyMap.from_yaml(hofmatt_yaml)


def _grid_xy(m, items):
    return [(float(p.x), float(p.y)) for p in (to_grid_frame(Point(it.y / 1e7, it.x / 1e7), m.grid) for it in items)]


def test_the_fence_is_the_real_shapes_not_cell_outlines(smap):
    shapes = split_polygons(fence_items(smap))
    assert [(cmd, len(g)) for cmd, g in shapes] == [
        (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, 8),  # 6 corners, the reflex one rounded by 2 segments
        (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 12),  # the farmyard's 4 corners, each rounded
        (MavCmd.NAV_FENCE_CIRCLE_EXCLUSION, 1),
    ]
    circle = shapes[2][1][0]
    assert circle.param1 == pytest.approx(45.0 + 3.0)
    area = to_grid_frame(smap.shapes.area_lonlat(), smap.grid)
    inclusion = Polygon(_grid_xy(smap, shapes[0][1]))
    # inside the area, and within 1e-2 m of the area shrunk exactly by 3 m (1e-7 degree rounding)
    assert area.covers(inclusion)
    exact = area.buffer(-3.0, quad_segs=64)
    assert inclusion.buffer(0.02).covers(exact)
    yard = Polygon(to_grid_frame(smap.shapes.zones[0].lonlat(), smap.grid).exterior)
    exclusion = Polygon(_grid_xy(smap, shapes[1][1]))
    assert exclusion.covers(yard) and yard.buffer(3.0 + 0.02, quad_segs=64).covers(exclusion)


def test_every_legal_leg_is_inside_the_inclusion_and_outside_every_exclusion(smap):
    shapes = split_polygons(fence_items(smap))
    inclusion = Polygon(_grid_xy(smap, shapes[0][1]))
    exclusion = Polygon(_grid_xy(smap, shapes[1][1]))
    (cx, cy), = _grid_xy(smap, shapes[2][1])
    radius = shapes[2][1][0].param1
    g, cs = smap.grid, smap.grid.cell_size_m
    table = move_table(g, smap.no_fly)
    reach = reachable(g, smap.start, smap.no_fly)  # the farmyard's hole is flyable but walled off: fenced with it
    assert (~reach).sum() == len(smap.no_fly) + 4
    legs = 0
    for i in range(g.n_cells):
        r, c = g.cell(i)
        if not reach[r, c]:
            continue
        for j in table[i][table[i] >= 0]:
            r2, c2 = g.cell(int(j))
            leg = LineString([(c * cs, r * cs), (c2 * cs, r2 * cs)])
            assert inclusion.covers(leg)
            assert not exclusion.intersects(leg)
            assert Point(cx, cy).distance(leg) > radius
            legs += 1
    assert legs > 300
    assert shapely.Point(smap.start[1] * cs, smap.start[0] * cs).within(inclusion)


def test_a_larger_inclusion_margin_never_cuts_into_the_flyable_cells(smap):
    default = split_polygons(fence_items(smap))[0][1]
    assert split_polygons(fence_items(smap, 50.0))[0][1] == default
    wider = Polygon(_grid_xy(smap, split_polygons(fence_items(smap, 0.0))[0][1]))
    assert wider.covers(Polygon(_grid_xy(smap, default))) and wider.area > Polygon(_grid_xy(smap, default)).area


def test_the_builder_refuses_a_leg_that_breaks_the_margin_to_a_real_zone(smap):
    # A map with the shapes but without the cells they give (made in code, not read): the cell checks see
    # nothing, the real-shape check refuses the leg that crosses the farmyard.
    from dataclasses import replace

    from mavsurv.errors import InputError
    from mavsurv.mission.items import MavFrame, MissionItem, deg_to_e7
    from mavsurv.mission.margins import check_legs

    bare = replace(smap, no_fly=frozenset(), targets=smap.targets)
    yard = to_grid_frame(smap.shapes.zones[0].lonlat(), smap.grid)
    cs = smap.grid.cell_size_m
    area = to_grid_frame(smap.shapes.area_lonlat(), smap.grid)
    free = [(c * cs, r * cs) for r, c in smap.grid.cells() if (r, c) not in smap.no_fly]
    a, b = next((a, b) for a in free for b in free if LineString([a, b]).crosses(yard)
                and area.boundary.distance(LineString([a, b])) > 3.0 and area.covers(LineString([a, b])))
    items = []
    for k, (gx, gy) in enumerate([a, b]):
        lat, lon = smap.grid.grid_to_latlon(gy / cs, gx / cs)
        items.append(MissionItem(seq=k, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_WAYPOINT,
                                 x=deg_to_e7(lat), y=deg_to_e7(lon), z=40.0))
    with pytest.raises(InputError) as exc:
        check_legs(bare, items, 3.0, (0.0, 0.0))
    assert str(exc.value) == ("the straight leg from item 0 to item 1 comes within the 3 m margin of no-fly zone "
                              "'farmyard and barns (the pond in the middle is open)'")
    check_legs(smap, items[:1], 3.0, (0.0, 0.0))  # one waypoint alone (no leg) is fine
