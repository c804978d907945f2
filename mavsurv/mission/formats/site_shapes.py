"""The site beside the mission: the map's area, no-fly zones and targets as GeoJSON features or KML placemarks.

``mavsurv export route.json --format geojson|kml`` and ``mavsurv plan --out`` add them
to the mission file, so the operator can lay the mission over the site in Google
Earth or QGIS, and the files read back with ``mavsurv site build``'s readers
(:mod:`mavsurv.survey.geodata`, ``docs/sites.md``):

* the area: a Polygon with its holes (``featureType`` ``siteArea``, name ``area``);
* a polygon zone: a Polygon with its holes (``siteNoFly``, the zone's name);
* a circle zone: its centre Point with ``radius_m`` (``siteNoFly``; the readers take
  it as the exact circle) and, for viewers that draw no circles, a polygon of
  :data:`CIRCLE_VERTICES` vertices on the circle (``siteNoFlyOutline``, also with
  ``radius_m``), inside the circle, so reading it back as a zone adds no no-fly cell;
* a target: a Point at its cell's centre with ``name`` and ``weight`` (``siteTarget``).

In KML they are Placemarks in a Folder "site", with ExtendedData ``weight`` and
``radius_m``; a circle is one Placemark whose MultiGeometry holds the outline and
the centre.  Export only.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Any

from mavsurv.survey.survey_map import SurveyMap

from ._geo import ccw_ring

CIRCLE_VERTICES = 72
"""Vertices of a circle zone's outline polygon (every 5 degrees, on the circle)."""

Ring = tuple[tuple[float, float], ...]


def _lonlat_ring(ring: Ring, *, ccw: bool) -> list[list[float]]:
    """A closed ``[lon, lat]`` ring, counter-clockwise (an outer ring) or clockwise (a hole), RFC 7946 7.1."""
    pts = ccw_ring([(lon, lat) for lat, lon in ring])
    out = [list(p) for p in pts]
    return out if ccw else out[::-1]


def _polygon(ring: Ring, holes: tuple[Ring, ...]) -> list[list[list[float]]]:
    return [_lonlat_ring(ring, ccw=True), *(_lonlat_ring(h, ccw=False) for h in holes)]


def circle_ring(smap: SurveyMap, lat_deg: float, lon_deg: float, radius_m: float) -> Ring:
    """:data:`CIRCLE_VERTICES` points on the circle, in the map's own tangent plane (the planner's frame)."""
    g = smap.grid
    e0, n0 = g.latlon_to_enu(lat_deg, lon_deg)
    pts = []
    for k in range(CIRCLE_VERTICES):
        a = 2 * math.pi * k / CIRCLE_VERTICES
        pts.append(g.enu_to_latlon(e0 + radius_m * math.sin(a), n0 + radius_m * math.cos(a)))
    return tuple((float(lat), float(lon)) for lat, lon in pts)


def _feature(geometry: dict[str, Any], **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": props}


def geojson_features(smap: SurveyMap) -> list[dict[str, Any]]:
    """The area, the zones and the targets of ``smap`` as GeoJSON Features (see the module text)."""
    out: list[dict[str, Any]] = []
    shapes = smap.shapes
    if shapes is not None:
        out.append(_feature({"type": "Polygon", "coordinates": _polygon(shapes.area, shapes.area_holes)},
                            featureType="siteArea", name="area"))
        for z in shapes.zones:
            if z.circle is None:
                out.append(_feature({"type": "Polygon", "coordinates": _polygon(z.polygon, z.holes)},
                                    featureType="siteNoFly", name=z.name))
                continue
            lat, lon, r = z.circle
            outline = _polygon(circle_ring(smap, lat, lon, r), ())
            out.append(_feature({"type": "Point", "coordinates": [lon, lat]},
                                featureType="siteNoFly", name=z.name, radius_m=r))
            out.append(_feature({"type": "Polygon", "coordinates": outline},
                                featureType="siteNoFlyOutline", name=z.name, radius_m=r))
    for t in smap.targets:
        lat, lon = smap.grid.cell_to_latlon(t.cell)
        out.append(_feature({"type": "Point", "coordinates": [float(lon), float(lat)]},
                            featureType="siteTarget", name=t.name, weight=t.weight, cell=list(t.cell)))
    return out


# -- KML ------------------------------------------------------------------------------------
def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    el = ET.SubElement(parent, tag, attrib)
    if text is not None:
        el.text = text
    return el


def _coords(ring: list[list[float]]) -> str:
    return " ".join(f"{lon!r},{lat!r}" for lon, lat in ring)


def _kml_polygon(parent: ET.Element, rings: list[list[list[float]]]) -> None:
    poly = _sub(parent, "Polygon")
    _sub(poly, "altitudeMode", "clampToGround")
    _sub(_sub(_sub(poly, "outerBoundaryIs"), "LinearRing"), "coordinates", _coords(rings[0]))
    for hole in rings[1:]:
        _sub(_sub(_sub(poly, "innerBoundaryIs"), "LinearRing"), "coordinates", _coords(hole))


def _data(pm: ET.Element, **values: float) -> None:
    ext = _sub(pm, "ExtendedData")
    for key, v in values.items():
        _sub(_sub(ext, "Data", name=key), "value", repr(float(v)))


def kml_folder(doc: ET.Element, smap: SurveyMap) -> None:
    """Append the Folder "site" (area, zones, targets of ``smap``) and its styles to a KML ``Document``."""
    st = _sub(doc, "Style", id="siteArea")
    ls = _sub(st, "LineStyle")
    _sub(ls, "color", "ffffffff")
    _sub(ls, "width", "2")
    _sub(_sub(st, "PolyStyle"), "fill", "0")
    st = _sub(doc, "Style", id="siteNoFly")
    ls = _sub(st, "LineStyle")
    _sub(ls, "color", "ff0000aa")
    ps = _sub(st, "PolyStyle")
    _sub(ps, "color", "600000aa")
    folder = _sub(doc, "Folder")
    _sub(folder, "name", "site")
    shapes = smap.shapes
    if shapes is not None:
        pm = _sub(folder, "Placemark")
        _sub(pm, "name", "area")
        _sub(pm, "styleUrl", "#siteArea")
        _kml_polygon(pm, _polygon(shapes.area, shapes.area_holes))
        for z in shapes.zones:
            pm = _sub(folder, "Placemark")
            _sub(pm, "name", z.name)
            _sub(pm, "styleUrl", "#siteNoFly")
            if z.circle is None:
                _kml_polygon(pm, _polygon(z.polygon, z.holes))
                continue
            lat, lon, r = z.circle
            _data(pm, radius_m=r)
            multi = _sub(pm, "MultiGeometry")
            _kml_polygon(multi, _polygon(circle_ring(smap, lat, lon, r), ()))
            _sub(_sub(multi, "Point"), "coordinates", f"{lon!r},{lat!r}")
    for t in smap.targets:
        lat, lon = smap.grid.cell_to_latlon(t.cell)
        pm = _sub(folder, "Placemark")
        _sub(pm, "name", t.name)
        _data(pm, weight=t.weight)
        _sub(_sub(pm, "Point"), "coordinates", f"{float(lon)!r},{float(lat)!r}")
