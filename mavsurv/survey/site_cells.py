"""The grid over a site: shapes in the grid's metric frame, and which cells may be flown.

The frame is the planner's own: pymap3d's WGS-84 tangent plane (ENU) at the grid
origin (:class:`~mavsurv.survey.grid.GeoGrid`, evaluated the same way), turned by
the grid's rotation, so that cell ``(r, c)`` is the square of side ``cell_size_m``
centred on ``(c · cell_size_m, r · cell_size_m)``.

**The cell rule** (``docs/sites.md``), with ``m`` the margin and a cell's square
taken as a closed set:

* a cell is flyable only if its whole square lies in the area shrunk by ``m``: the
  area covers the square and the square is at least ``m`` from the area's boundary
  (outer ring and holes); a square whose edge lies exactly ``m`` inside stays flyable;
* a cell that comes within ``m`` of a no-fly zone is no-fly: distance < ``m``
  (exactly ``m`` stays flyable); with ``m = 0`` a square that only touches a zone
  (an edge or a corner) stays flyable, one that overlaps it does not;
* a circle of radius ``R`` is a zone: no-fly when the square is closer than ``R + m``
  to its centre (exact: no polygon approximation of the circle).

Because a route moves between the centres of flyable cells, and a diagonal only
where both orthogonal cells are flyable (:func:`~mavsurv.survey.grid.move_allowed`),
every leg lies inside flyable squares: every route keeps ``m`` from every zone and
from the area's edge.  Distances are shapely's (GEOS), exact for polygons; cells
near a shape are found with an STRtree ``dwithin`` query first.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pymap3d
import shapely

from mavsurv.survey.grid import GeoGrid


def lonlat_to_enu(geom: Any, lat0_deg: float, lon0_deg: float) -> Any:
    """A lon/lat shape on the WGS-84 tangent plane at (lat0, lon0), as GeoGrid.latlon_to_enu does it."""
    def f(xy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        lon, lat = xy[:, 0], xy[:, 1]
        _, _, u = pymap3d.geodetic2enu(lat, lon, 0.0, lat0_deg, lon0_deg, 0.0)
        e, n, _ = pymap3d.geodetic2enu(lat, lon, -np.asarray(u), lat0_deg, lon0_deg, 0.0)
        return np.column_stack([np.asarray(e, dtype=np.float64), np.asarray(n, dtype=np.float64)])
    return shapely.transform(geom, f)


def rotate_enu(geom: Any, rotation_deg: float) -> Any:
    """ENU metres -> the grid's metric frame (x along the columns, y along the rows), as GeoGrid.enu_to_grid."""
    t = np.radians(rotation_deg)
    c, s = float(np.cos(t)), float(np.sin(t))

    def f(xy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        e, n = xy[:, 0], xy[:, 1]
        return np.column_stack([e * c - n * s, e * s + n * c])
    return shapely.transform(geom, f)


def to_grid_frame(geom: Any, grid: GeoGrid) -> Any:
    """A lon/lat shape in ``grid``'s metric frame (cell (r, c) centred on (c·size, r·size))."""
    return rotate_enu(lonlat_to_enu(geom, grid.lat_deg, grid.lon_deg), grid.rotation_deg)


def cell_squares(rows: int, cols: int, cell_size_m: float) -> npt.NDArray[Any]:
    """Every cell's square in the grid frame, row-major."""
    r, c = np.divmod(np.arange(rows * cols), cols)
    h = cell_size_m / 2
    x, y = c * cell_size_m, r * cell_size_m
    out: npt.NDArray[Any] = shapely.box(x - h, y - h, x + h, y + h)
    return out


def flyable_cells(
    area: Any,
    zones: Sequence[Any],
    circles: Sequence[tuple[float, float, float]],
    rows: int,
    cols: int,
    cell_size_m: float,
    margin_m: float,
) -> npt.NDArray[np.bool_]:
    """``(rows, cols)``: True where the cell rule (module docstring) lets a cell be flown.

    Args:
        area: the area polygon in the grid frame.
        zones: no-fly polygons in the grid frame.
        circles: no-fly circles as (x, y, radius_m) in the grid frame.
        rows: grid rows.
        cols: grid columns.
        cell_size_m: cell edge.
        margin_m: the margin m >= 0.
    """
    squares = cell_squares(rows, cols, cell_size_m)
    shapely.prepare(area)
    ok: npt.NDArray[np.bool_] = np.asarray(shapely.covers(area, squares), dtype=bool)
    tree = shapely.STRtree(squares)
    if margin_m > 0:
        near = tree.query(area.boundary, predicate="dwithin", distance=margin_m)
        near = near[ok[near]]
        ok[near[shapely.distance(area.boundary, squares[near]) < margin_m]] = False
    for zone in zones:
        near = tree.query(zone, predicate="dwithin", distance=margin_m) if margin_m > 0 else \
            tree.query(zone, predicate="intersects")
        near = near[ok[near]]
        if margin_m > 0:
            bad = shapely.distance(zone, squares[near]) < margin_m
        else:
            bad = ~shapely.touches(zone, squares[near])
        ok[near[bad]] = False
    for x, y, radius in circles:
        centre = shapely.Point(x, y)
        near = tree.query(centre, predicate="dwithin", distance=radius + margin_m)
        near = near[ok[near]]
        ok[near[shapely.distance(centre, squares[near]) < radius + margin_m]] = False
    return ok.reshape(rows, cols)
