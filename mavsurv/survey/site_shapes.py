"""The real shapes a ``map.yaml`` may keep: the area (with holes) and the no-fly zones, in lat/lon.

```yaml
area: {polygon: [[lat, lon], ...], holes: [[[lat, lon], ...], ...]}
no_fly_zones:
  - {name: farmyard, polygon: [[lat, lon], ...], holes: [...]}
  - {name: mast, circle: {lat_deg: 46.93, lon_deg: 7.48, radius_m: 45}}
```

When a map has them, its no-fly cells are derived from them by the cell rule of
:mod:`~mavsurv.survey.site_cells` (plus any cells listed in ``no_fly``), so a hand
edit of a zone re-plans correctly; the mission's geofence is built from them
(:mod:`~mavsurv.mission.site_fence`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point
from shapely.geometry import Polygon as ShapelyPolygon

from mavsurv.errors import MapError
from mavsurv.survey.grid import Cell, GeoGrid
from mavsurv.survey.site_cells import flyable_cells, to_grid_frame

Ring = tuple[tuple[float, float], ...]
"""Vertices as (lat_deg, lon_deg), not closed."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Zone:
    """A no-fly zone: a polygon (with holes) or a circle ``(lat_deg, lon_deg, radius_m)``."""

    name: str
    polygon: Ring = ()
    holes: tuple[Ring, ...] = ()
    circle: tuple[float, float, float] | None = None

    def lonlat(self) -> Any:
        """The polygon as a shapely shape in lon/lat, or the circle's centre point."""
        if self.circle is not None:
            return Point(self.circle[1], self.circle[0])
        return _poly(self.polygon, self.holes)

    def to_dict(self) -> dict[str, Any]:
        """The ``no_fly_zones`` entry."""
        if self.circle is not None:
            lat, lon, r = self.circle
            return {"name": self.name, "circle": {"lat_deg": lat, "lon_deg": lon, "radius_m": r}}
        return {"name": self.name, "polygon": [list(p) for p in self.polygon],
                **({"holes": [[list(p) for p in h] for h in self.holes]} if self.holes else {})}


@dataclass(frozen=True, slots=True, kw_only=True)
class SiteShapes:
    """The area and the zones of a built site."""

    area: Ring
    area_holes: tuple[Ring, ...] = ()
    zones: tuple[Zone, ...] = ()

    def area_lonlat(self) -> Any:
        """The area as a shapely polygon in lon/lat."""
        return _poly(self.area, self.area_holes)

    def to_dict(self) -> dict[str, Any]:
        """The ``area`` and ``no_fly_zones`` fields."""
        area: dict[str, Any] = {"polygon": [list(p) for p in self.area]}
        if self.area_holes:
            area["holes"] = [[list(p) for p in h] for h in self.area_holes]
        return {"area": area, "no_fly_zones": [z.to_dict() for z in self.zones]}

    def no_fly_cells(self, grid: GeoGrid, margin_m: float) -> frozenset[Cell]:
        """The cells the cell rule marks no-fly on ``grid``."""
        area = to_grid_frame(self.area_lonlat(), grid)
        polys = [to_grid_frame(z.lonlat(), grid) for z in self.zones if z.circle is None]
        circles = []
        for z in self.zones:
            if z.circle is not None:
                p = to_grid_frame(z.lonlat(), grid)
                circles.append((float(p.x), float(p.y), z.circle[2]))
        free = flyable_cells(area, polys, circles, grid.rows, grid.cols, grid.cell_size_m, margin_m)
        return frozenset((int(r), int(c)) for r, c in zip(*np.nonzero(~free), strict=True))


def _poly(ring: Ring, holes: tuple[Ring, ...]) -> Any:
    return ShapelyPolygon([(lon, lat) for lat, lon in ring], [[(lon, lat) for lat, lon in h] for h in holes])


def _ring(val: Any, key: str, path: str | None) -> Ring:
    if not isinstance(val, list) or len(val) < 3:
        raise MapError(key, "expected a list of 3 or more [lat, lon]", path)
    out = []
    for i, p in enumerate(val):
        ok = isinstance(p, list) and len(p) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in p)
        if not ok or not (-90 < p[0] < 90 and -180 <= p[1] <= 180):
            raise MapError(f"{key}[{i}]", f"expected [lat, lon] in degrees, got {p!r}", path)
        out.append((float(p[0]), float(p[1])))
    return tuple(out)


def _holes(val: Any, key: str, path: str | None) -> tuple[Ring, ...]:
    if val is None:
        return ()
    if not isinstance(val, list):
        raise MapError(key, "expected a list of rings", path)
    return tuple(_ring(h, f"{key}[{i}]", path) for i, h in enumerate(val))


def _valid(geom: Any, key: str, path: str | None) -> None:
    if not shapely.is_valid(geom):
        raise MapError(key, f"not a valid polygon ({shapely.is_valid_reason(geom)})", path)


def read_shapes(data: Mapping[str, Any], path: str | None) -> SiteShapes | None:
    """The ``area`` and ``no_fly_zones`` fields, checked (None when the map has no ``area``)."""
    raw_area = data.get("area")
    raw_zones = data.get("no_fly_zones")
    if raw_area is None:
        if raw_zones:
            raise MapError("no_fly_zones", "needs 'area' (the zones are judged against the area)", path)
        return None
    if not isinstance(raw_area, Mapping) or set(map(str, raw_area)) - {"polygon", "holes"}:
        raise MapError("area", "expected {polygon: [[lat, lon], ...], holes: [...]}", path)
    shapes = SiteShapes(area=_ring(raw_area.get("polygon"), "area.polygon", path),
                        area_holes=_holes(raw_area.get("holes"), "area.holes", path))
    _valid(shapes.area_lonlat(), "area", path)
    if raw_zones is None:
        raw_zones = []
    if not isinstance(raw_zones, list):
        raise MapError("no_fly_zones", "expected a list of {name, polygon} or {name, circle}", path)
    zones = []
    for i, z in enumerate(raw_zones):
        key = f"no_fly_zones[{i}]"
        if not isinstance(z, Mapping) or ("polygon" in z) == ("circle" in z):
            raise MapError(key, "expected {name, polygon: [[lat, lon], ...]} or {name, circle: {...}}", path)
        name = str(z.get("name", f"zone {i}"))
        if "circle" in z:
            c = z["circle"]
            raw = [c.get(k) for k in ("lat_deg", "lon_deg", "radius_m")] if isinstance(c, Mapping) else []
            vals = [float(v) for v in raw if isinstance(v, (int, float)) and not isinstance(v, bool)]
            if len(vals) != 3 or not all(math.isfinite(v) for v in vals) \
                    or not (-90 < vals[0] < 90 and -180 <= vals[1] <= 180 and vals[2] > 0):
                raise MapError(f"{key}.circle", "expected {lat_deg, lon_deg, radius_m > 0}", path)
            zones.append(Zone(name=name, circle=(vals[0], vals[1], vals[2])))
        else:
            zone = Zone(name=name, polygon=_ring(z["polygon"], f"{key}.polygon", path),
                        holes=_holes(z.get("holes"), f"{key}.holes", path))
            _valid(zone.lonlat(), key, path)
            zones.append(zone)
    return SiteShapes(area=shapes.area, area_holes=shapes.area_holes, zones=tuple(zones))
