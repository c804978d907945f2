"""``mavsurv site build``: a ``map.yaml`` from an area, no-fly zones and targets in geodata files.

:func:`build_site` reads the files (:mod:`~mavsurv.survey.geodata.readers`), lays a
grid over the area (aligned with its minimum-area bounding rectangle for
``rotation_deg=None``), marks the cells by the rule of
:mod:`~mavsurv.survey.site_cells`, snaps the targets to their cells, picks the
start and returns the map as a validated :class:`~mavsurv.survey.survey_map.SurveyMap`
and its mapping.  Every problem is refused before anything is written.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pymap3d
import shapely
from shapely.geometry import Point

from mavsurv.errors import MapError
from mavsurv.survey.geodata.features import Feature, GeodataError, GeodataErrors, check_valid
from mavsurv.survey.geodata.readers import read_features
from mavsurv.survey.grid import GeoGrid, reachable
from mavsurv.survey.site_cells import flyable_cells, lonlat_to_enu, rotate_enu, to_grid_frame
from mavsurv.survey.site_shapes import SiteShapes, Zone
from mavsurv.survey.survey_map import MAX_GRID_EXTENT_M, SurveyMap


@dataclass(frozen=True, slots=True, kw_only=True)
class SiteOptions:
    """How to lay the grid (the ``site build`` options)."""

    cell_size_m: float
    rotation_deg: float | None = None
    """None: align with the area's minimum-area bounding rectangle (``--rotation-deg auto``)."""
    altitude_m: float = 40.0
    margin_m: float = 3.0
    name: str | None = None
    start_latlon: tuple[float, float] | None = None
    objective: str = "patrol"
    fix: bool = False


@dataclass(frozen=True, slots=True)
class BuiltSite:
    """The result: the validated map and its ``map.yaml`` mapping."""

    survey_map: SurveyMap
    data: dict[str, Any]
    flyable: int


def build_site(area_path: str, no_fly_paths: list[str], targets_path: str | None, opts: SiteOptions) -> BuiltSite:
    """Build the map (raises :class:`GeodataError` / :class:`GeodataErrors`, exit 2).

    ``targets_path`` is optional in the signature only so that its absence gets its own line.
    """
    if targets_path is None:
        raise GeodataError(f"--targets: objective {opts.objective} needs targets; give --targets FILE "
                           "(GeoJSON/KML points, CSV lat,lon[,name,weight], QGC rally points)")
    area_feats = read_features(area_path)
    areas = [check_valid(f, fix=opts.fix) for f in area_feats if f.is_polygon and f.inclusion is not False]
    if not areas:
        raise GeodataError(f"{area_path}: no polygon for the area (the file holds {_kinds(area_feats)})")
    zones = [f for f in area_feats if f.inclusion is False and (f.is_polygon or f.is_circle)]
    for path in no_fly_paths:
        feats = read_features(path)
        mine = [f for f in feats if (f.is_polygon or f.is_circle) and f.inclusion is not True]
        for f in feats:
            if f.is_point and f.inclusion is None:
                raise GeodataError(f"{f.label()}: a point is no no-fly zone (give it a radius_m to make a circle)")
        if not mine:
            raise GeodataError(f"{path}: no polygon or circle for a no-fly zone (the file holds {_kinds(feats)})")
        zones.extend(check_valid(f, fix=opts.fix) if f.is_polygon else f for f in mine)
    feats = read_features(targets_path)
    targets = [f for f in feats if f.is_point]
    if not targets:
        raise GeodataError(f"{targets_path}: no points for targets (the file holds {_kinds(feats)})")
    if opts.objective != "route" and len(targets) < 2:
        raise GeodataError(f"{targets_path}: objective {opts.objective} needs at least 2 targets to make a loop; "
                           "the file holds 1")

    area_ll = shapely.union_all([f.geometry for f in areas])
    c_ll = area_ll.centroid
    lat0, lon0 = float(c_ll.y), float(c_ll.x)
    for f in [*areas, *[z for z in zones if z.is_polygon]]:
        x0, y0, x1, y1 = lonlat_to_enu(f.geometry, lat0, lon0).bounds
        side = max(x1 - x0, y1 - y0)
        if side > MAX_GRID_EXTENT_M:
            raise GeodataError(f"{f.label()}: the polygon is {side / 1000:.1f} km across; "
                               f"at most {MAX_GRID_EXTENT_M / 1000:g} km")
    area_enu = lonlat_to_enu(area_ll, lat0, lon0)
    rotation = _auto_rotation(area_enu) if opts.rotation_deg is None else opts.rotation_deg
    grid = _lay_grid(area_ll, area_enu, lat0, lon0, rotation, opts)

    area_g = to_grid_frame(area_ll, grid)
    zone_g = [(z, to_grid_frame(z.geometry, grid)) for z in zones]
    polys = [g for z, g in zone_g if z.is_polygon]
    circles = [(float(g.x), float(g.y), float(z.radius_m or 0.0)) for z, g in zone_g if z.is_circle]
    free = flyable_cells(area_g, polys, circles, grid.rows, grid.cols, grid.cell_size_m, opts.margin_m)
    if not free.any():
        zone_union = shapely.union_all([_shape_m(z, g) for z, g in zone_g]) if zone_g else None
        if zone_union is not None and zone_union.covers(area_g):
            covering = [z for z, g in zone_g if _shape_m(z, g).covers(area_g)]
            who = covering[0].label() if covering else ", ".join(dict.fromkeys(z.source for z in zones))
            raise GeodataError(f"{who}: the no-fly zones cover the whole area")
        raise GeodataError(f"{area_path}: no cell of {opts.cell_size_m:g} m fits in the area at "
                           f"{opts.margin_m:g} m from its edge and the zones")

    cells = _snap_targets(targets, area_g, zone_g, grid, free)
    start = _start(opts, area_g, grid, free, set(cells.values()))
    no_fly = {(int(r), int(c)) for r, c in zip(*np.nonzero(~free), strict=True)}
    reach = reachable(grid, start, no_fly)
    lines = [f"{f.label()}: unreachable from the start [{start[0]}, {start[1]}] (the no-fly cells wall it off)"
             for f, cell in zip(targets, cells.values(), strict=True) if not reach[cell]]
    if lines:
        raise GeodataErrors(lines)

    name = opts.name or _name_from(area_path)
    data: dict[str, Any] = {
        "name": name,
        "description": f"built by mavsurv site build from {Path(area_path).name}"
        + "".join(f", {Path(p).name}" for p in [*no_fly_paths, targets_path]),
        "origin": {"lat_deg": grid.lat_deg, "lon_deg": grid.lon_deg, "alt_m": 0.0},
        "cell_size_m": grid.cell_size_m,
        "rows": grid.rows,
        "cols": grid.cols,
        "rotation_deg": grid.rotation_deg,
        "altitude_m": opts.altitude_m,
        "objective": opts.objective,
        "start": list(start),
        **({} if opts.objective != "route" else {"end": list(_end(grid, free, start, set(cells.values())))}),
        "targets": [{"name": f.name or f"T{i + 1}", "cell": list(cell),
                     **({"weight": f.weight} if f.weight != 1.0 else {})}
                    for i, (f, cell) in enumerate(zip(targets, cells.values(), strict=True))],
        "no_fly_margin_m": opts.margin_m,
    }
    shapes = _shapes(area_ll, zones)
    if shapes is not None:  # the map keeps the real shapes; its no-fly cells are derived from them
        data.update(shapes.to_dict())
    else:  # an area of several parts: the cells only
        data["no_fly"] = [list(c) for c in sorted(no_fly)]
    try:
        smap = SurveyMap.from_dict(data, objective=None)
    except MapError as exc:
        raise GeodataError(f"the built map is refused: field '{exc.field}': {exc.message}") from None
    if smap.no_fly != no_fly:  # the same rule on the same grid: a difference is a bug, not bad input
        raise AssertionError(f"derived no-fly cells differ from the built ones by {len(smap.no_fly ^ no_fly)}")
    return BuiltSite(survey_map=smap, data=data, flyable=int(free.sum()))


def _ring(coords: Any) -> tuple[tuple[float, float], ...]:
    pts = list(coords)[:-1]  # shapely rings are closed
    return tuple((float(y), float(x)) for x, y in pts)


def _shapes(area_ll: Any, zones: list[Feature]) -> SiteShapes | None:
    if area_ll.geom_type != "Polygon":
        return None
    out: list[Zone] = []
    for z in zones:
        name = z.name or f"{Path(z.source).name} feature {z.index}"
        if z.is_circle:
            out.append(Zone(name=name, circle=(float(z.geometry.y), float(z.geometry.x), float(z.radius_m or 0.0))))
            continue
        parts = list(getattr(z.geometry, "geoms", [z.geometry]))
        for k, part in enumerate(parts):
            out.append(Zone(name=name if len(parts) == 1 else f"{name} ({k + 1})", polygon=_ring(part.exterior.coords),
                            holes=tuple(_ring(h.coords) for h in part.interiors)))
    return SiteShapes(area=_ring(area_ll.exterior.coords), area_holes=tuple(_ring(h.coords) for h in area_ll.interiors),
                      zones=tuple(out))


def _kinds(feats: list[Feature]) -> str:
    n_poly = sum(f.is_polygon for f in feats)
    n_circ = sum(f.is_circle for f in feats)
    n_pt = sum(f.is_point for f in feats)
    parts = [f"{n} {w}{'' if n == 1 else 's'}" for n, w in ((n_poly, "polygon"), (n_circ, "circle"),
                                                            (n_pt, "point")) if n]
    return ", ".join(parts) or "no usable shape"


def _shape_m(z: Feature, g: Any) -> Any:
    return g.buffer(z.radius_m, quad_segs=64) if z.is_circle else g


def _auto_rotation(area_enu: Any) -> float:
    """The clockwise grid rotation in [0, 90) that lines the columns up with the minimum-area rectangle."""
    rect = shapely.oriented_envelope(area_enu)
    if rect.geom_type != "Polygon":
        return 0.0
    xy = np.asarray(rect.exterior.coords)
    d = np.diff(xy, axis=0)
    e, n = d[np.argmax(np.hypot(d[:, 0], d[:, 1]))]
    heading = math.degrees(math.atan2(e, n))  # compass heading of the long side
    return round((heading - 90.0) % 90.0, 2) % 90.0


def _lay_grid(area_ll: Any, area_enu: Any, lat0: float, lon0: float, rotation: float, opts: SiteOptions) -> GeoGrid:
    cs = opts.cell_size_m
    x0, y0, x1, y1 = rotate_enu(area_enu, rotation).bounds
    gx, gy = x0 + cs / 2, y0 + cs / 2  # centre of cell (0, 0) in the rotated frame
    t = math.radians(rotation)
    e, n = gx * math.cos(t) + gy * math.sin(t), -gx * math.sin(t) + gy * math.cos(t)
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, lat0, lon0, 0.0)
    lat, lon = round(float(lat), 8), round(float(lon), 8)
    rows = max(1, math.ceil((y1 - y0 - 0.01) / cs))
    cols = max(1, math.ceil((x1 - x0 - 0.01) / cs))
    probe = GeoGrid(lat_deg=lat, lon_deg=lon, alt_m=0.0, cell_size_m=cs, rows=rows, cols=cols,
                    rotation_deg=rotation)
    # In the origin's own tangent plane the far edge moves by millimetres: cover all of the
    # area but a sliver under 1 cm (no cell could be flown in it anyway).
    _, _, bx1, by1 = rotate_enu(lonlat_to_enu(area_ll, lat, lon), rotation).bounds
    rows = max(rows, math.ceil((by1 + cs / 2 - 0.01) / cs))
    cols = max(cols, math.ceil((bx1 + cs / 2 - 0.01) / cs))
    if rows * cols < 2:
        cols = 2
    return GeoGrid(lat_deg=probe.lat_deg, lon_deg=probe.lon_deg, alt_m=0.0, cell_size_m=cs, rows=rows,
                   cols=cols, rotation_deg=rotation)


def _snap_targets(targets: list[Feature], area_g: Any, zone_g: list[tuple[Feature, Any]], grid: GeoGrid,
                  free: Any) -> dict[int, tuple[int, int]]:
    lines: list[str] = []
    cells: dict[int, tuple[int, int]] = {}
    owner: dict[tuple[int, int], Feature] = {}
    for k, f in enumerate(targets):
        p = to_grid_frame(f.geometry, grid)
        lat, lon = f.geometry.y, f.geometry.x
        if not area_g.covers(p):
            swapped = to_grid_frame(Point(lat, lon), grid) if abs(lon) < 90 else None
            if swapped is not None and area_g.covers(swapped):
                lines.append(f"{f.label()}: ({lat:.7f}, {lon:.7f}) lies outside the area, inside it only with "
                             "latitude and longitude swapped (the file gives them the wrong way round?)")
            else:
                lines.append(f"{f.label()}: ({lat:.7f}, {lon:.7f}) lies outside the area")
            continue
        inside = next((z for z, g in zone_g if _shape_m(z, g).intersects(p)), None)
        if inside is not None:
            lines.append(f"{f.label()}: lies inside the no-fly zone {inside.label()}")
            continue
        cell = (round(p.y / grid.cell_size_m), round(p.x / grid.cell_size_m))
        if not grid.contains(cell) or not free[cell]:
            lines.append(f"{f.label()}: its cell [{cell[0]}, {cell[1]}] is no-fly "
                         "(within the margin of a zone or of the area's edge)")
            continue
        if cell in owner:
            lines.append(f"{f.label()}: shares the cell [{cell[0]}, {cell[1]}] with {owner[cell].label()}")
            continue
        owner[cell] = f
        cells[k] = cell
    if lines:
        raise GeodataErrors(lines)
    return cells


def _start(opts: SiteOptions, area_g: Any, grid: GeoGrid, free: Any, taken: set[tuple[int, int]]) -> tuple[int, int]:
    if opts.start_latlon is not None:
        p = to_grid_frame(Point(opts.start_latlon[1], opts.start_latlon[0]), grid)
        if not area_g.covers(p):
            raise GeodataError(f"--start {opts.start_latlon[0]:.7f},{opts.start_latlon[1]:.7f} lies outside the area")
    else:
        p = area_g.centroid
    rr, cc = np.nonzero(free)
    keep = np.array([(int(r), int(c)) not in taken for r, c in zip(rr, cc, strict=True)], dtype=bool)
    rr, cc = rr[keep], cc[keep]
    if rr.size == 0:
        raise GeodataError("no flyable cell is left for the start: every one holds a target")
    d = np.hypot(cc * grid.cell_size_m - p.x, rr * grid.cell_size_m - p.y)
    i = int(np.argmin(d))
    return (int(rr[i]), int(cc[i]))


def _end(grid: GeoGrid, free: Any, start: tuple[int, int], taken: set[tuple[int, int]]) -> tuple[int, int]:
    """A route's landing cell: the flyable cell nearest the start (a route's end must differ from its start)."""
    rr, cc = np.nonzero(free)
    best = min(((abs(int(r) - start[0]) + abs(int(c) - start[1]), int(r), int(c)) for r, c in zip(rr, cc, strict=True)
                if (int(r), int(c)) != start and (int(r), int(c)) not in taken), default=None)
    if best is None:
        raise GeodataError("no flyable cell is left for the route's end")
    return (best[1], best[2])


def _name_from(path: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9._-]+", "-", Path(path).stem).strip("-._")
    return stem or "site"
