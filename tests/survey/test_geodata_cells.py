"""The cell rule at its edges, and (hypothesis) every legal leg keeps the margin to the real shapes."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon, box

from mavsurv.survey.grid import GeoGrid, move_table
from mavsurv.survey.site_cells import flyable_cells

CS = 10.0  # cell (r, c) is the square of side 10 centred on (10 c, 10 r)


def free(area, zones=(), circles=(), rows=3, cols=5, margin=0.0):
    return flyable_cells(area, list(zones), list(circles), rows, cols, CS, margin)


def test_an_area_whose_edge_is_the_cells_edge_keeps_them_all_at_margin_zero():
    assert free(box(-5, -5, 45, 25)).all()
    assert not free(box(-5, -5, 45, 24.999))[2].any()  # the top row sticks out by 1 mm


def test_a_cell_exactly_the_margin_inside_the_area_stays_flyable():
    area = box(-8, -8, 48, 28)  # every cell square is >= 3 m inside
    assert free(area, margin=3.0).all()
    edge = ~free(area, margin=3.001)
    assert edge[0].all() and edge[2].all() and edge[:, 0].all() and edge[:, 4].all()
    assert not edge[1, 1:4].any()


def test_a_cell_centre_exactly_on_the_margin_line_is_no_fly():
    # area edge at x = -3: the area shrunk by 3 m starts at x = 0, the centre line of column 0.
    ok = free(box(-3, -8, 48, 28), margin=3.0)
    assert not ok[:, 0].any()
    assert ok[:, 1:].all()


def test_a_cell_touching_a_zone_only_at_its_corner():
    zone = Polygon([(5, 5), (12, 6), (6, 12)])  # touches cell (0, 0) at its corner (5, 5) only
    area = box(-5, -5, 45, 25)
    at0 = free(area, [zone])
    assert at0[0, 0] and at0[0, 1] and at0[1, 0]  # only touching: no overlap, margin 0 is kept
    assert not at0[1, 1]  # the zone lies inside this one
    at_half = free(area, [zone], margin=0.5)
    assert not at_half[0, 0] and not at_half[0, 1] and not at_half[1, 0]


def test_a_zone_exactly_the_margin_away():
    area = box(-8, -8, 98, 28)
    zone = box(8, -5, 20, 5)  # 3 m east of cell (0, 0)'s square
    assert free(area, [zone], rows=3, cols=10, margin=3.0)[0, 0]
    assert not free(area, [zone], rows=3, cols=10, margin=3.25)[0, 0]


def test_a_circle_is_exact_not_a_polygon():
    area = box(-8, -8, 98, 28)
    circle = (20.0, 0.0, 12.0)  # 15 m from the edge x = 5 of cell (0, 0)
    assert free(area, circles=[circle], rows=3, cols=10, margin=3.0)[0, 0]
    assert not free(area, circles=[circle], rows=3, cols=10, margin=3.01)[0, 0]
    # a cell the circle's polygon approximation would miss: its corner is 0.001 m inside the circle
    r = float(np.hypot(15.0, 5.0)) + 0.001
    assert not free(area, circles=[(20.0, 10.0, r)], rows=3, cols=10)[0, 0]


@st.composite
def sites(draw):
    rows, cols = draw(st.integers(3, 9)), draw(st.integers(3, 9))
    n = draw(st.integers(3, 10))  # a star-shaped polygon: simple, and as concave as chance makes it
    angles = sorted(draw(st.lists(st.floats(0, 2 * np.pi, exclude_max=True), min_size=n, max_size=n, unique=True)))
    radii = draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n))
    cx, cy, sx, sy = (cols - 1) * CS / 2, (rows - 1) * CS / 2, cols * CS / 2, rows * CS / 2
    area = Polygon([(cx + sx * q * np.cos(a), cy + sy * q * np.sin(a)) for a, q in zip(angles, radii, strict=True)])
    zones = []
    for _ in range(draw(st.integers(0, 3))):
        x, y = draw(st.floats(0, cols * CS)), draw(st.floats(0, rows * CS))
        w, h = draw(st.floats(0.1, 25)), draw(st.floats(0.1, 25))
        zones.append(box(x, y, x + w, y + h))
    circles = [(draw(st.floats(0, cols * CS)), draw(st.floats(0, rows * CS)), draw(st.floats(0.1, 15)))
               for _ in range(draw(st.integers(0, 2)))]
    margin = draw(st.sampled_from([0.0, 0.5, 2.0, 4.9]))
    return rows, cols, area, zones, circles, margin


@settings(max_examples=60, deadline=None)
@given(sites())
def test_every_legal_leg_keeps_the_margin_to_the_real_shapes(site):
    rows, cols, area, zones, circles, margin = site
    if not area.is_valid or area.area < 1:
        return
    ok = flyable_cells(area, zones, circles, rows, cols, CS, margin)
    grid = GeoGrid(lat_deg=47.0, lon_deg=8.0, alt_m=0.0, cell_size_m=CS, rows=rows, cols=cols)
    blocked = [(int(r), int(c)) for r, c in zip(*np.nonzero(~ok), strict=True)]
    table = move_table(grid, blocked)
    eps = 1e-7
    for i in np.flatnonzero(ok.ravel()):
        r, c = divmod(int(i), cols)
        centre = Point(c * CS, r * CS)
        legs = [LineString([centre, Point((j % cols) * CS, (j // cols) * CS)]) for j in table[i] if j >= 0]
        for leg in [*legs, centre]:
            assert area.covers(leg) or area.buffer(eps).covers(leg)
            assert area.boundary.distance(leg) >= margin - eps
            for z in zones:
                assert z.distance(leg) >= margin - eps
                if margin == 0:
                    assert not z.buffer(-eps).intersects(leg)
            for x, y, radius in circles:
                assert Point(x, y).distance(leg) >= radius + margin - eps
