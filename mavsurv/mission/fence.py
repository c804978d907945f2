"""Geofence for a survey map: an inclusion polygon around the grid, an exclusion polygon per no-fly region.

The fence goes to the vehicle as MAV_MISSION_TYPE_FENCE items
(``MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION`` 5001 /
``..._EXCLUSION`` 5002), one item per vertex, sent polygon by polygon, each
vertex carrying the polygon's vertex count in ``param1`` (MAVLink common.xml).

A no-fly *region* is a set of no-fly cells connected through shared edges.
Its outline is traced on the grid's cell corners, so an L-shaped region is one
6-vertex polygon and a single cell is its 4 corners.  A region whose outline is
not one simple loop (it encloses free cells, or two of its cells touch only at
a corner inside it) is fenced cell by cell instead, which keeps every polygon
simple (MAVLink requires non-self-intersecting polygons) and never fences off
a free cell.  Corners are converted with the grid's own geodesy, so rotated
grids need nothing special.

Margins (``docs/safety.md``): each exclusion outline is grown outward by the
map's ``no_fly_margin_m`` with square (mitred) corners, which is exactly the
union of its cells each grown by the margin; the inclusion polygon is the grid's
cell area grown by the same margin unless another margin is asked for.  A route
keeps the margin from every no-fly cell, so it stays outside the grown
exclusions and inside the grown inclusion, and a vehicle with its fence enabled
does not breach it by flying the plan.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, MissionType, deg_to_e7
from mavsurv.survey.grid import Cell, GeoGrid
from mavsurv.survey.survey_map import SurveyMap

Polygon = list[tuple[float, float]]
"""Vertices as (lat_deg, lon_deg), not closed (the last vertex is not repeated)."""

_Corner = tuple[int, int]  # (row, col) of a cell corner: the SW corner of cell (r, c) is (r, c)


def no_fly_regions(no_fly: Iterable[Cell]) -> list[list[Cell]]:
    """Edge-connected components of the no-fly cells, each sorted, in order of their first cell.

    >>> no_fly_regions([(0, 0), (0, 1), (2, 2), (1, 3)])
    [[(0, 0), (0, 1)], [(1, 3)], [(2, 2)]]
    """
    left = set(no_fly)
    regions: list[list[Cell]] = []
    for seed in sorted(left):
        if seed not in left:
            continue
        left.discard(seed)
        stack, comp = [seed], [seed]
        while stack:
            r, c = stack.pop()
            for nb in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if nb in left:
                    left.discard(nb)
                    stack.append(nb)
                    comp.append(nb)
        regions.append(sorted(comp))
    return regions


def region_outlines(region: Sequence[Cell]) -> list[list[_Corner]]:
    """Outline(s) of one region as loops of cell corners, collinear corners removed.

    One loop when the region is a simple polygon; otherwise one square per cell.

    >>> region_outlines([(0, 0), (0, 1), (1, 0)])
    [[(0, 0), (0, 2), (1, 2), (1, 1), (2, 1), (2, 0)]]
    """
    cells = set(region)
    # Directed boundary edges, counter-clockwise around the region (col = x east, row = y north).
    edges: dict[_Corner, list[_Corner]] = {}

    def add(a: _Corner, b: _Corner) -> None:
        edges.setdefault(a, []).append(b)

    for r, c in cells:
        if (r - 1, c) not in cells:  # south side, west -> east
            add((r, c), (r, c + 1))
        if (r, c + 1) not in cells:  # east side, south -> north
            add((r, c + 1), (r + 1, c + 1))
        if (r + 1, c) not in cells:  # north side, east -> west
            add((r + 1, c + 1), (r + 1, c))
        if (r, c - 1) not in cells:  # west side, north -> south
            add((r + 1, c), (r, c))
    n_edges = sum(len(v) for v in edges.values())
    if any(len(v) > 1 for v in edges.values()):
        return [_square(cell) for cell in sorted(cells)]
    start = min(edges)
    loop = [start]
    cur = edges[start][0]
    while cur != start:
        loop.append(cur)
        cur = edges[cur][0]
    if len(loop) != n_edges:  # a hole: more than one boundary loop
        return [_square(cell) for cell in sorted(cells)]
    return [_drop_collinear(loop)]


def _square(cell: Cell) -> list[_Corner]:
    r, c = cell
    return [(r, c), (r, c + 1), (r + 1, c + 1), (r + 1, c)]


def _drop_collinear(loop: list[_Corner]) -> list[_Corner]:
    n = len(loop)
    out = []
    for i in range(n):
        a, b, c = loop[i - 1], loop[i], loop[(i + 1) % n]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if cross != 0:
            out.append(b)
    return out


def corner_latlon(grid: GeoGrid, corner: tuple[float, float]) -> tuple[float, float]:
    """A cell corner (corner coordinates, possibly offset) as (lat_deg, lon_deg)."""
    return grid.grid_to_latlon(corner[0] - 0.5, corner[1] - 0.5)


def grow_loop(loop: Sequence[_Corner], by_cells: float) -> list[tuple[float, float]]:
    """A counter-clockwise rectilinear loop offset outward by ``by_cells`` with mitred corners.

    Each vertex moves by the sum of the outward unit normals of its two edges (an
    edge heading (d_row, d_col) has its outward normal (-d_col, d_row) on a loop
    that is counter-clockwise with col = x, row = y).

    >>> grow_loop([(0, 0), (0, 1), (1, 1), (1, 0)], 0.25)
    [(-0.25, -0.25), (-0.25, 1.25), (1.25, 1.25), (1.25, -0.25)]
    """
    n = len(loop)
    out: list[tuple[float, float]] = []
    for i in range(n):
        a, b, c = loop[i - 1], loop[i], loop[(i + 1) % n]
        nr = nc = 0.0
        for (r0, c0), (r1, c1) in ((a, b), (b, c)):
            dr, dc = _sign(r1 - r0), _sign(c1 - c0)
            nr, nc = nr - dc, nc + dr
        out.append((b[0] + by_cells * nr, b[1] + by_cells * nc))
    return out


def _sign(v: int) -> int:
    return (v > 0) - (v < 0)


def fence_polygons(
    survey_map: SurveyMap, margin_m: float | None = None, *, no_fly_margin_m: float | None = None
) -> tuple[Polygon, list[Polygon]]:
    """The inclusion polygon (grid edge + ``margin_m``) and the exclusion polygons (no-fly outlines + margin).

    Args:
        survey_map: the map.
        margin_m: distance from the grid's outer cell edges to the inclusion fence, >= 0;
            None = the map's ``no_fly_margin_m``.
        no_fly_margin_m: how far the exclusion polygons lie outside the no-fly cells;
            None = the map's ``no_fly_margin_m``.

    Returns:
        ``(inclusion, exclusions)``, vertices as (lat_deg, lon_deg).
    """
    nf_margin = survey_map.no_fly_margin_m if no_fly_margin_m is None else no_fly_margin_m
    inc_margin = survey_map.no_fly_margin_m if margin_m is None else margin_m
    if not inc_margin >= 0:
        raise ValueError(f"fence margin_m={margin_m} not understood.")
    if not 0 <= nf_margin < survey_map.grid.cell_size_m / 2:
        raise ValueError(f"fence no_fly_margin_m={no_fly_margin_m} not understood.")
    grid = survey_map.grid
    inclusion = grid.corners_latlon(inc_margin)
    by_cells = nf_margin / grid.cell_size_m
    exclusions = [
        [corner_latlon(grid, k) for k in grow_loop(loop, by_cells)]
        for region in no_fly_regions(survey_map.no_fly)
        for loop in region_outlines(region)
    ]
    return inclusion, exclusions


def polygon_items(polygons: Iterable[tuple[bool, Polygon]], start_seq: int = 0) -> list[MissionItem]:
    """Fence items for ``(inclusion, vertices)`` polygons, numbered from ``start_seq``.

    Vertices go in frame GLOBAL_INT (what PX4 and ArduPilot accept for fences),
    ``param1`` = vertex count, ``param2`` = inclusion group 0.
    """
    items: list[MissionItem] = []
    for inclusion, poly in polygons:
        if len(poly) < 3:
            raise ValueError(f"a fence polygon with {len(poly)} vertices not understood (3 or more).")
        cmd = (
            MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        )
        for lat, lon in poly:
            items.append(
                MissionItem(
                    seq=start_seq + len(items),
                    frame=MavFrame.GLOBAL_INT,
                    command=cmd,
                    autocontinue=0,
                    param1=float(len(poly)),
                    x=deg_to_e7(lat),
                    y=deg_to_e7(lon),
                    mission_type=MissionType.FENCE,
                )
            )
    return items


def fence_items(survey_map: SurveyMap, margin_m: float | None = None) -> tuple[MissionItem, ...]:
    """The map's whole fence as MAV_MISSION_TYPE_FENCE items: inclusion first, then exclusions.

    ``margin_m`` is the inclusion margin (None = the map's ``no_fly_margin_m``);
    exclusions are grown by the map's ``no_fly_margin_m``.  A map that keeps its real
    shapes (``area``, ``no_fly_zones``) is fenced by them instead (:mod:`~mavsurv.mission.site_fence`).
    """
    if survey_map.shapes is not None:
        from mavsurv.mission.site_fence import shape_fence_items

        return shape_fence_items(survey_map, margin_m)
    inclusion, exclusions = fence_polygons(survey_map, margin_m)
    return tuple(polygon_items([(True, inclusion)] + [(False, p) for p in exclusions]))


def split_polygons(fence: Sequence[MissionItem]) -> list[tuple[int, list[MissionItem]]]:
    """Group fence items into shapes: ``(command, items)``; a polygon's items share a command and count.

    Circles (5003/5004) and the return point (5000) are one item each.

    Raises:
        ValueError: if a polygon's vertex count disagrees with the items that follow.
    """
    shapes: list[tuple[int, list[MissionItem]]] = []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = int(it.param1)
            group = list(fence[i : i + n])
            if n < 3 or n != it.param1 or len(group) != n or any(
                g.command != it.command or g.param1 != it.param1 for g in group
            ):
                raise ValueError(f"fence item {i}: polygon vertex count {it.param1:g} does not match its vertices.")
            shapes.append((it.command, group))
            i += n
        else:
            shapes.append((it.command, [it]))
            i += 1
    return shapes
