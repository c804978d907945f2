"""Geo-referenced square grid: cells <-> local ENU metres <-> WGS-84 lat/lon.

Conventions (see ``docs/map-format.md``):

* The origin is the centre of cell ``(0, 0)``; rows run north, columns east.
* ``rotation_deg`` turns the whole grid clockwise (seen from above) about the
  origin, like a compass heading: with 90 deg, rows run east.
* Geodesy is pymap3d's WGS-84 local tangent plane (ENU) at the origin, which
  agrees with an azimuthal-equidistant projection to well under 1 cm at 5 km.

>>> g = GeoGrid(lat_deg=47.0, lon_deg=8.0, alt_m=400.0, cell_size_m=20.0, rows=3, cols=4)
>>> g.cell_to_enu((1, 2))
(40.0, 20.0)
>>> g.latlon_to_cell(*g.cell_to_latlon((2, 3)))
(2, 3)
"""

from __future__ import annotations

import math
from collections.abc import Container, Iterable, Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pymap3d

Cell = tuple[int, int]
"""A grid cell as ``(row, col)``."""

#: The 8 king moves in the paper's order (Table I): left-up, up, right-up, right,
#: right-down, down, left-down, left.  Each is ``(d_row, d_col)`` with rows
#: growing north, so "up" is north.
KING_MOVES: tuple[Cell, ...] = (
    (1, -1),
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
)
ACTION_NAMES: tuple[str, ...] = (
    "left-up",
    "up",
    "right-up",
    "right",
    "right-down",
    "down",
    "left-down",
    "left",
)


@dataclass(frozen=True, slots=True, kw_only=True)
class GeoGrid:
    """A rows x cols grid of square cells anchored at a WGS-84 origin.

    Args:
        lat_deg: latitude of the centre of cell (0, 0).
        lon_deg: longitude of the centre of cell (0, 0).
        alt_m: ground altitude AMSL at the origin (home altitude).
        cell_size_m: edge length of a cell.
        rows: number of rows (running north before rotation).
        cols: number of columns (running east before rotation).
        rotation_deg: clockwise rotation of the grid about the origin.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float
    cell_size_m: float
    rows: int
    cols: int
    rotation_deg: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90.0 < self.lat_deg < 90.0):
            raise ValueError(f"lat_deg={self.lat_deg} not understood.")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"lon_deg={self.lon_deg} not understood.")
        if not math.isfinite(self.alt_m):
            raise ValueError(f"alt_m={self.alt_m} not understood.")
        if not (math.isfinite(self.cell_size_m) and self.cell_size_m > 0):
            raise ValueError(f"cell_size_m={self.cell_size_m} not understood.")
        if self.rows <= 0 or self.cols <= 0:
            raise ValueError(f"rows={self.rows}, cols={self.cols} not understood.")
        if not math.isfinite(self.rotation_deg):
            raise ValueError(f"rotation_deg={self.rotation_deg} not understood.")

    # -- cells ---------------------------------------------------------------
    @property
    def n_cells(self) -> int:
        """Number of cells (the paper's N_P)."""
        return self.rows * self.cols

    def contains(self, cell: Cell) -> bool:
        """Whether ``cell`` lies on the grid."""
        r, c = cell
        return 0 <= r < self.rows and 0 <= c < self.cols

    def index(self, cell: Cell) -> int:
        """Row-major index of ``cell``; raises ``ValueError`` off the grid."""
        if not self.contains(cell):
            raise ValueError(f"cell {cell} is outside the {self.rows}x{self.cols} grid.")
        return cell[0] * self.cols + cell[1]

    def cell(self, index: int) -> Cell:
        """Inverse of :meth:`index`."""
        if not 0 <= index < self.n_cells:
            raise ValueError(f"cell index {index} not understood.")
        return divmod(index, self.cols)

    def cells(self) -> Iterator[Cell]:
        """All cells in row-major order."""
        for r in range(self.rows):
            for c in range(self.cols):
                yield (r, c)

    # -- local metres ----------------------------------------------------------
    def _rot(self) -> tuple[float, float]:
        t = math.radians(self.rotation_deg)
        return math.cos(t), math.sin(t)

    def grid_to_enu(self, row: float, col: float) -> tuple[float, float]:
        """Fractional (row, col) -> (east_m, north_m) from the origin."""
        x = col * self.cell_size_m  # east before rotation
        y = row * self.cell_size_m  # north before rotation
        c, s = self._rot()
        return (x * c + y * s, -x * s + y * c)

    def enu_to_grid(self, east_m: float, north_m: float) -> tuple[float, float]:
        """(east_m, north_m) -> fractional (row, col)."""
        c, s = self._rot()
        x = east_m * c - north_m * s
        y = east_m * s + north_m * c
        return (y / self.cell_size_m, x / self.cell_size_m)

    def cell_to_enu(self, cell: Cell) -> tuple[float, float]:
        """Centre of ``cell`` as (east_m, north_m) from the origin."""
        e, n = self.grid_to_enu(float(cell[0]), float(cell[1]))
        return (round(e, 9), round(n, 9))

    # -- WGS-84 ----------------------------------------------------------------
    def enu_to_latlon(self, east_m: float, north_m: float) -> tuple[float, float]:
        """Local (east_m, north_m) on the tangent plane -> (lat_deg, lon_deg)."""
        lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, self.lat_deg, self.lon_deg, 0.0)
        return (float(lat), float(lon))

    def latlon_to_enu(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(lat_deg, lon_deg) -> local (east_m, north_m) on the tangent plane."""
        # The tangent plane rises above the ellipsoid away from the origin (about
        # d^2 / 2R: 2 m at 5 km).  Evaluate the point at the height that puts it on
        # the plane (u = 0), so that this is the exact inverse of enu_to_latlon.
        _, _, u = pymap3d.geodetic2enu(lat_deg, lon_deg, 0.0, self.lat_deg, self.lon_deg, 0.0)
        e, n, _ = pymap3d.geodetic2enu(lat_deg, lon_deg, -float(u), self.lat_deg, self.lon_deg, 0.0)
        return (float(e), float(n))

    def grid_to_latlon(self, row: float, col: float) -> tuple[float, float]:
        """Fractional (row, col) -> (lat_deg, lon_deg)."""
        return self.enu_to_latlon(*self.grid_to_enu(row, col))

    def latlon_to_grid(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(lat_deg, lon_deg) -> fractional (row, col)."""
        return self.enu_to_grid(*self.latlon_to_enu(lat_deg, lon_deg))

    def cell_to_latlon(self, cell: Cell) -> tuple[float, float]:
        """Centre of ``cell`` as (lat_deg, lon_deg)."""
        return self.grid_to_latlon(float(cell[0]), float(cell[1]))

    def latlon_to_cell(self, lat_deg: float, lon_deg: float) -> Cell:
        """The cell whose centre is nearest to (lat_deg, lon_deg).

        Raises:
            ValueError: if the point lies outside the grid (beyond half a cell
                from the outermost centres).
        """
        r, c = self.latlon_to_grid(lat_deg, lon_deg)
        cell = (round(r), round(c))
        if not self.contains(cell):
            raise ValueError(
                f"point ({lat_deg:.7f}, {lon_deg:.7f}) lies outside the {self.rows}x{self.cols} grid."
            )
        return cell

    def corners_latlon(self, margin_m: float = 0.0) -> list[tuple[float, float]]:
        """Outer corners of the grid (cell edges, plus ``margin_m``), clockwise from SW."""
        m = margin_m / self.cell_size_m
        lo_r, hi_r = -0.5 - m, self.rows - 0.5 + m
        lo_c, hi_c = -0.5 - m, self.cols - 0.5 + m
        pts = [(lo_r, lo_c), (hi_r, lo_c), (hi_r, hi_c), (lo_r, hi_c)]
        return [self.grid_to_latlon(r, c) for r, c in pts]

    def cell_corners_latlon(self, cell: Cell) -> list[tuple[float, float]]:
        """The four corners of one cell, clockwise from its SW corner."""
        r, c = cell
        pts = [(r - 0.5, c - 0.5), (r + 0.5, c - 0.5), (r + 0.5, c + 0.5), (r - 0.5, c + 0.5)]
        return [self.grid_to_latlon(a, b) for a, b in pts]

    def centres_latlon(self) -> np.ndarray:
        """(n_cells, 2) array of every cell centre's (lat_deg, lon_deg), row-major."""
        return np.array([self.cell_to_latlon(c) for c in self.cells()], dtype=np.float64)


def king_neighbours(cell: Cell) -> Iterator[Cell]:
    """The 8 cells a king move away, in :data:`KING_MOVES` order (may be off-grid)."""
    for dr, dc in KING_MOVES:
        yield (cell[0] + dr, cell[1] + dc)


def move_allowed(grid: GeoGrid, blocked: Container[Cell], cell: Cell, move: Cell) -> bool:
    """Whether the king move ``move`` = (d_row, d_col) from ``cell`` is legal.

    A move never ends off the grid or in a ``blocked`` (no-fly) cell, and a diagonal
    move is allowed only if both orthogonal cells it passes between are flyable:
    otherwise the straight line between the two centres would cut the corner of a
    no-fly cell (and two diagonal no-fly cells would form a wall with a gap).

    >>> g = GeoGrid(lat_deg=47.0, lon_deg=8.0, alt_m=0.0, cell_size_m=10.0, rows=2, cols=2)
    >>> move_allowed(g, {(0, 1)}, (0, 0), (1, 1))  # would clip the corner of (0, 1)
    False
    >>> move_allowed(g, set(), (0, 0), (1, 1))
    True
    """
    dr, dc = move
    dest = (cell[0] + dr, cell[1] + dc)
    if not grid.contains(dest) or dest in blocked:
        return False
    return dr == 0 or dc == 0 or ((cell[0] + dr, cell[1]) not in blocked and (cell[0], cell[1] + dc) not in blocked)


def move_table(grid: GeoGrid, blocked: Iterable[Cell]) -> npt.NDArray[np.int64]:
    """Destination cell index of every (cell, king move) pair, -1 where :func:`move_allowed` says no.

    Shape ``(grid.n_cells, 8)``, columns in :data:`KING_MOVES` order; vectorised, so
    it is cheap on 1000 x 1000 grids.
    """
    n = grid.n_cells
    free = np.ones(n, dtype=bool)
    for c in blocked:
        free[grid.index(c)] = False
    rows = np.arange(n, dtype=np.int64) // grid.cols
    cols = np.arange(n, dtype=np.int64) % grid.cols

    def index_or_minus1(r: npt.NDArray[np.int64], c: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        on = (r >= 0) & (r < grid.rows) & (c >= 0) & (c < grid.cols)
        idx = np.where(on, r * grid.cols + c, -1)
        ok = on & free[np.maximum(idx, 0)]
        return np.where(ok, idx, -1)

    table = np.empty((n, len(KING_MOVES)), dtype=np.int64)
    for a, (dr, dc) in enumerate(KING_MOVES):
        dest = index_or_minus1(rows + dr, cols + dc)
        if dr != 0 and dc != 0:
            side_a = index_or_minus1(rows + dr, cols)
            side_b = index_or_minus1(rows, cols + dc)
            dest = np.where((side_a >= 0) & (side_b >= 0), dest, -1)
        table[:, a] = dest
    return table


def king_distance_grid(
    grid: GeoGrid, source: Cell, blocked: Iterable[Cell] = (), *, max_distance: int | None = None
) -> npt.NDArray[np.int32]:
    """Breadth-first king-move distance from ``source`` to every cell, ``(rows, cols)``, -1 where unreachable.

    Only legal moves (:func:`move_allowed`) are taken: no-fly cells are never
    entered and their corners never cut.  Vectorised level by level over the
    frontier; ``max_distance`` stops the search after that many moves (farther
    cells stay -1), so a bounded question costs ``max_distance`` levels on any grid.
    """
    rows, cols = grid.rows, grid.cols
    free = np.ones((rows, cols), dtype=bool)
    for r, c in blocked:
        free[r, c] = False
    dist = np.full((rows, cols), -1, dtype=np.int32)
    if not (grid.contains(source) and free[source]):
        return dist
    dist[source] = 0
    fr = np.array([source[0]], dtype=np.int64)
    fc = np.array([source[1]], dtype=np.int64)
    level = 0
    while fr.size and (max_distance is None or level < max_distance):
        level += 1
        nr_parts, nc_parts = [], []
        for dr, dc in KING_MOVES:
            nr, nc = fr + dr, fc + dc
            ok = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
            nr, nc, r0, c0 = nr[ok], nc[ok], fr[ok], fc[ok]
            ok = free[nr, nc] & (dist[nr, nc] < 0)
            if dr and dc:  # both orthogonal cells passed between must be flyable
                ok &= free[r0 + dr, c0] & free[r0, c0 + dc]
            nr_parts.append(nr[ok])
            nc_parts.append(nc[ok])
        nr = np.concatenate(nr_parts)
        nc = np.concatenate(nc_parts)
        dist[nr, nc] = level  # duplicates write the same level
        flat = np.unique(nr * cols + nc)
        fr, fc = flat // cols, flat % cols
    return dist


def reachable(grid: GeoGrid, source: Cell, blocked: Iterable[Cell] = ()) -> npt.NDArray[np.bool_]:
    """``(rows, cols)``: the cells some sequence of legal king moves reaches from ``source``.

    Under :func:`move_allowed` a diagonal move is legal only where both orthogonal
    cells it passes are flyable, so it can always be replaced by two orthogonal
    moves: reachability is exactly 4-connectivity of the flyable cells, which
    ``scipy.ndimage.label`` computes in C in well under a second on 3000 x 3000.
    Up to :data:`SMALL_GRID_CELLS` cells a breadth-first search over the same four
    neighbours answers in milliseconds, without the 0.25 s import of ``scipy.ndimage``
    that every ``plan`` would otherwise pay when it loads its map (equal answers:
    ``tests/survey/test_reachable.py``).
    """
    free = np.ones((grid.rows, grid.cols), dtype=bool)
    for r, c in blocked:
        free[r, c] = False
    if not (grid.contains(source) and free[source]):
        return np.zeros_like(free)
    if grid.n_cells <= SMALL_GRID_CELLS:
        return _reachable_bfs(free, source)
    from scipy import ndimage  # here, not at the top: 1 s of import that `upload` of a mission file never needs

    labels, _n = ndimage.label(free, structure=np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]]))
    out: npt.NDArray[np.bool_] = labels == labels[source]
    return out


#: Grids up to this many cells are searched without scipy (:func:`reachable`).
SMALL_GRID_CELLS = 10_000


def _reachable_bfs(free: npt.NDArray[np.bool_], source: Cell) -> npt.NDArray[np.bool_]:
    """The 4-connected component of ``source`` among the ``free`` cells (a flyable ``source``)."""
    rows, cols = free.shape
    seen = np.zeros_like(free)
    seen[source] = True
    todo = [source]
    while todo:
        r, c = todo.pop()
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < rows and 0 <= nc < cols and free[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                todo.append((nr, nc))
    return seen


def king_distances(grid: GeoGrid, source: Cell, blocked: Iterable[Cell] = ()) -> dict[Cell, int]:
    """:func:`king_distance_grid` as a dict of the reachable cells (for small grids)."""
    dist = king_distance_grid(grid, source, blocked)
    rr, cc = np.nonzero(dist >= 0)
    return {(int(r), int(c)): int(dist[r, c]) for r, c in zip(rr, cc, strict=True)}


def horizontal_distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Horizontal distance in metres between two nearby points, on the WGS-84 tangent plane at the first.

    The one distance of flown tracks: time lags (:mod:`mavsurv.flight.timelag`), the fleet's
    separation and base rules, and the live page's passes (:mod:`mavsurv.view.tracker`).

    >>> round(horizontal_distance_m(47.0, 8.0, 47.001, 8.0), 1)
    111.2
    """
    e, n, _u = pymap3d.geodetic2enu(lat2_deg, lon2_deg, 0.0, lat1_deg, lon1_deg, 0.0)
    return math.hypot(float(e), float(n))
