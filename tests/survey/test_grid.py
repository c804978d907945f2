"""Geodesy and cell arithmetic of GeoGrid."""

from __future__ import annotations

import math

import pymap3d.vincenty as vincenty
import pytest

from mavsurv.survey.grid import KING_MOVES, GeoGrid, king_distances


def _grid(rotation_deg: float = 0.0, lat_deg: float = 47.397742, rows: int = 6, cols: int = 6,
          cell_size_m: float = 20.0) -> GeoGrid:
    return GeoGrid(lat_deg=lat_deg, lon_deg=8.545594, alt_m=488.0, cell_size_m=cell_size_m,
                   rows=rows, cols=cols, rotation_deg=rotation_deg)


@pytest.mark.parametrize("rotation_deg", [0.0, 17.5, 90.0, 135.0, -60.0, 270.0])
@pytest.mark.parametrize("lat_deg", [0.3, 47.397742, -33.9, 69.6])
def test_round_trip_under_1cm_at_5km(rotation_deg: float, lat_deg: float) -> None:
    # 250 x 250 cells of 20 m: the far corner is ~7 km from the origin.
    g = _grid(rotation_deg, lat_deg, rows=250, cols=250)
    worst_m = 0.0
    for cell in [(0, 0), (249, 249), (177, 177), (0, 249), (249, 0), (125, 31), (3, 200)]:
        lat, lon = g.cell_to_latlon(cell)
        assert g.latlon_to_cell(lat, lon) == cell
        r, c = g.latlon_to_grid(lat, lon)
        worst_m = max(worst_m, math.hypot(r - cell[0], c - cell[1]) * g.cell_size_m)
    assert worst_m < 0.01


@pytest.mark.parametrize("rotation_deg", [0.0, 30.0, 90.0])
def test_cell_spacing_matches_geodesic_distance(rotation_deg: float) -> None:
    g = _grid(rotation_deg, rows=260, cols=260)
    lat0, lon0 = g.cell_to_latlon((0, 0))
    for cell, expect_m in [((0, 1), 20.0), ((1, 0), 20.0), ((0, 250), 5000.0), ((250, 0), 5000.0),
                           ((1, 1), 20.0 * math.sqrt(2))]:
        lat, lon = g.cell_to_latlon(cell)
        dist_m, _ = vincenty.vdist(lat0, lon0, lat, lon)
        # The tangent plane departs from the geodesic by ~d^3/R^2: millimetres at 5 km.
        assert dist_m == pytest.approx(expect_m, abs=0.01)


def test_rotation_is_clockwise_like_a_heading() -> None:
    g = _grid(90.0)
    east_m, north_m = g.cell_to_enu((1, 0))  # one row "up" the grid
    assert east_m == pytest.approx(20.0)
    assert north_m == pytest.approx(0.0, abs=1e-9)
    lat0, lon0 = g.cell_to_latlon((0, 0))
    lat1, lon1 = g.cell_to_latlon((1, 0))
    _, az_deg = vincenty.vdist(lat0, lon0, lat1, lon1)
    assert az_deg == pytest.approx(90.0, abs=0.01)


def test_unrotated_rows_run_north_cols_east() -> None:
    g = _grid()
    lat0, lon0 = g.cell_to_latlon((0, 0))
    assert (lat0, lon0) == pytest.approx((g.lat_deg, g.lon_deg), abs=1e-12)
    lat_n, lon_n = g.cell_to_latlon((1, 0))
    lat_e, lon_e = g.cell_to_latlon((0, 1))
    assert lat_n > lat0 and lon_n == pytest.approx(lon0, abs=1e-12)
    assert lon_e > lon0 and lat_e == pytest.approx(lat0, abs=1e-9)


def test_index_round_trip_and_bounds() -> None:
    g = _grid(rows=4, cols=7)
    assert [g.cell(g.index(c)) for c in g.cells()] == list(g.cells())
    assert [g.index(c) for c in g.cells()] == list(range(28))
    for bad in [(-1, 0), (4, 0), (0, 7), (0, -1)]:
        assert not g.contains(bad)
        with pytest.raises(ValueError):
            g.index(bad)
    with pytest.raises(ValueError):
        g.cell(28)


def test_snapping_outside_grid_raises() -> None:
    g = _grid()
    lat, lon = g.grid_to_latlon(2.0, 6.6)  # more than half a cell east of the last column
    with pytest.raises(ValueError, match="outside"):
        g.latlon_to_cell(lat, lon)
    lat, lon = g.grid_to_latlon(2.4, 5.4)
    assert g.latlon_to_cell(lat, lon) == (2, 5)


def test_corners_enclose_the_cells() -> None:
    g = _grid(25.0)
    corners = g.corners_latlon(margin_m=10.0)
    rc = [g.latlon_to_grid(*p) for p in corners]
    assert rc[0] == pytest.approx((-1.0, -1.0), abs=1e-9)
    assert rc[2] == pytest.approx((6.0, 6.0), abs=1e-9)


@pytest.mark.parametrize("bad", [
    dict(cell_size_m=0.0), dict(cell_size_m=-3.0), dict(rows=0), dict(cols=-1),
    dict(lat_deg=91.0), dict(lon_deg=float("nan")),
])
def test_invalid_grid_rejected(bad: dict) -> None:
    kw = dict(lat_deg=47.0, lon_deg=8.0, alt_m=0.0, cell_size_m=10.0, rows=3, cols=3)
    kw.update(bad)
    with pytest.raises(ValueError, match="not understood"):
        GeoGrid(**kw)


def test_king_distances_respect_no_fly() -> None:
    g = _grid(rows=3, cols=3)
    wall = [(0, 1), (1, 1)]
    d = king_distances(g, (0, 0), wall)
    assert d[(0, 2)] == 6  # around the wall through row 2; no diagonal clips a wall corner
    assert (1, 1) not in d
    assert len(KING_MOVES) == 8 and len(set(KING_MOVES)) == 8
