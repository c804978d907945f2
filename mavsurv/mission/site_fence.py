"""The geofence of a map that keeps its real shapes (``area``, ``no_fly_zones``; ``docs/sites.md``).

* inclusion: the area shrunk by the no-fly margin, or by a smaller inclusion margin when
  one is asked for (its outer ring; the area's holes, grown by the no-fly margin, become
  exclusions);
* exclusions: each polygon zone's outer ring grown by the map's ``no_fly_margin_m``
  (a zone's hole is fenced with it: no route reaches a hole from outside its zone);
* circles: one ``NAV_FENCE_CIRCLE_EXCLUSION`` item each, radius grown by the margin.

Growing and shrinking are shapely buffers in the grid's metric frame with round
joins of 2 segments a quarter circle: the polygon's vertices lie on the true
offset curve and its chords inside it, so the grown exclusion lies within the
margin of its zone and the shrunk inclusion contains the area shrunk exactly by
the margin.  A route, which keeps the margin (the cell rule), is therefore
inside the inclusion and outside every exclusion.  These are not cell outlines.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely

from mavsurv.mission.items import MavCmd, MavFrame, MissionItem, MissionType, deg_to_e7
from mavsurv.survey.site_cells import to_grid_frame
from mavsurv.survey.survey_map import SurveyMap

_QUAD_SEGS = 2


def _to_latlon(ring: Any, survey_map: SurveyMap) -> list[tuple[float, float]]:
    grid = survey_map.grid
    pts = np.asarray(ring.coords)[:-1]
    out = []
    for x, y in pts:
        out.append(grid.grid_to_latlon(float(y) / grid.cell_size_m, float(x) / grid.cell_size_m))
    return out


def shape_fence(survey_map: SurveyMap, margin_m: float | None = None) -> tuple[
        list[tuple[float, float]], list[list[tuple[float, float]]], list[tuple[float, float, float]]]:
    """``(inclusion, exclusion polygons, exclusion circles (lat, lon, radius_m))`` from the real shapes."""
    shapes = survey_map.shapes
    if shapes is None:
        raise ValueError("the map keeps no real shapes.")
    grid = survey_map.grid
    m = survey_map.no_fly_margin_m
    # The inclusion margin (``--fence-margin-m``, for a cell map the distance beyond the grid) may only
    # shrink the area less than the no-fly margin: more would cut into the flyable cells.
    inc_m = m if margin_m is None else min(max(margin_m, 0.0), m)
    area = to_grid_frame(shapes.area_lonlat(), grid)
    shrunk = area.buffer(-inc_m, quad_segs=_QUAD_SEGS) if inc_m > 0 else area
    parts = list(getattr(shrunk, "geoms", [shrunk]))
    s_r, s_c = survey_map.start
    start = shapely.Point(s_c * grid.cell_size_m, s_r * grid.cell_size_m)
    part = next((p for p in parts if p.covers(start)), max(parts, key=lambda p: p.area))
    inclusion = _to_latlon(shapely.Polygon(part.exterior).normalize().exterior, survey_map)
    exclusions: list[list[tuple[float, float]]] = []
    for hole in area.interiors:
        grown = shapely.Polygon(hole).buffer(m, quad_segs=_QUAD_SEGS)
        exclusions.append(_to_latlon(shapely.Polygon(grown.exterior).normalize().exterior, survey_map))
    circles = []
    for z in shapes.zones:
        if z.circle is not None:
            circles.append((z.circle[0], z.circle[1], z.circle[2] + m))
            continue
        g = shapely.Polygon(to_grid_frame(z.lonlat(), grid).exterior)
        grown = g.buffer(m, quad_segs=_QUAD_SEGS) if m > 0 else g
        exclusions.append(_to_latlon(shapely.Polygon(grown.exterior).normalize().exterior, survey_map))
    return inclusion, exclusions, circles


def shape_fence_items(survey_map: SurveyMap, margin_m: float | None = None) -> tuple[MissionItem, ...]:
    """The real-shape fence as MAV_MISSION_TYPE_FENCE items: inclusion, exclusion polygons, then circles."""
    inclusion, exclusions, circles = shape_fence(survey_map, margin_m)
    items: list[MissionItem] = []
    for cmd, poly in [(MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, inclusion)] + [
            (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, p) for p in exclusions]:
        for lat, lon in poly:  # as mission.fence.polygon_items: param1 = vertex count, frame GLOBAL_INT
            items.append(MissionItem(seq=len(items), frame=MavFrame.GLOBAL_INT, command=cmd, autocontinue=0,
                                     param1=float(len(poly)), x=deg_to_e7(lat), y=deg_to_e7(lon),
                                     mission_type=MissionType.FENCE))
    for lat, lon, radius in circles:
        items.append(MissionItem(seq=len(items), frame=MavFrame.GLOBAL_INT, command=MavCmd.NAV_FENCE_CIRCLE_EXCLUSION,
                                 autocontinue=0, param1=float(radius), x=deg_to_e7(lat), y=deg_to_e7(lon),
                                 mission_type=MissionType.FENCE))
    return tuple(items)


def check_shape_leg(survey_map: SurveyMap, p_m: tuple[float, float], q_m: tuple[float, float], margin_m: float,
                    where: str) -> None:
    """Refuse a straight leg (grid-frame metres) that comes within ``margin_m`` of a real zone or the area's edge.

    Raises:
        InputError: naming the leg (``where``) and the zone.
    """
    from mavsurv.errors import InputError

    shapes = survey_map.shapes
    if shapes is None:
        return
    grid = survey_map.grid
    leg = shapely.LineString([p_m, q_m]) if p_m != q_m else shapely.Point(p_m)
    eps = 1e-6  # metres: the rounding of a waypoint's 1e-7 degree is far larger and is covered by the cell rule
    area = to_grid_frame(shapes.area_lonlat(), grid)
    if not area.covers(leg) or area.boundary.distance(leg) < margin_m - eps:
        raise InputError(f"{where} comes within the {margin_m:g} m margin of the area's edge")
    for z in shapes.zones:
        g = to_grid_frame(z.lonlat(), grid)
        keep = margin_m + (z.circle[2] if z.circle is not None else 0.0)
        if g.distance(leg) < keep - eps or (z.circle is None and g.intersects(leg)):
            raise InputError(f"{where} comes within the {margin_m:g} m margin of no-fly zone '{z.name}'")
