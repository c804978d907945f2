"""KML and KMZ (Google Earth): Placemarks with Polygon (outer and inner boundaries), MultiGeometry, Point.

Folders and Documents nest to any depth; a Placemark's ``<name>`` and its
ExtendedData ``weight`` / ``radius_m`` (``<Data name="weight"><value>``, or a
SchemaData ``SimpleData``) are kept.  A file with a ``NetworkLink`` is refused
(its shapes live on a server this command does not fetch), as is a KMZ without a
``.kml`` document.  Parsed with the standard library's ElementTree (expat: entity
expansion is bounded, external entities are not loaded).
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile
from typing import Any

from shapely.geometry import MultiPolygon, Point, Polygon

from mavsurv.survey.geodata.features import Feature, GeodataError, parse_radius, parse_weight


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def read_kml(path: str, data: bytes, *, kmz: bool) -> list[Feature]:
    """Every Placemark's shapes, in document order."""
    if kmz:
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as zf:
                names = [n for n in zf.namelist() if n.lower().endswith(".kml")]
                if not names:
                    raise GeodataError(f"{path}: a KMZ with no document (no .kml inside)")
                doc = "doc.kml" if "doc.kml" in names else sorted(names, key=lambda n: (n.count("/"), n))[0]
                data = zf.read(doc)
        except zipfile.BadZipFile:
            raise GeodataError(f"{path}: not a KMZ (not a zip archive)") from None
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise GeodataError(f"{path}: malformed KML ({exc})") from None
    if _local(root.tag) != "kml":
        raise GeodataError(f"{path}: not KML (the root element is <{_local(root.tag)}>)")
    for el in root.iter():
        if _local(el.tag) == "NetworkLink":
            href = next((c.text for c in el.iter() if _local(c.tag) == "href"), None)
            raise GeodataError(f"{path}: a KML with a NetworkLink ({(href or '').strip() or 'no href'}); "
                               "save the linked shapes into the file (Google Earth: Save Place As)")
    out: list[Feature] = []
    index = 0
    for pm in root.iter():
        if _local(pm.tag) != "Placemark":
            continue
        name = (_child_text(pm, "name") or "").strip()
        where = f"{path}: feature {index}" + (f" '{name}'" if name else "")
        extended = _extended(pm)
        weight = parse_weight(extended.get("weight"), where)
        radius = parse_radius(extended.get("radius_m"), where)
        for geom in _geometries(pm, where):
            out.append(Feature(source=path, index=index, name=name, geometry=geom, weight=weight,
                               radius_m=radius if geom.geom_type == "Point" else None))
        index += 1
    return out


def _child_text(el: ET.Element, name: str) -> str | None:
    for c in el:
        if _local(c.tag) == name:
            return c.text
    return None


def _extended(pm: ET.Element) -> dict[str, str]:
    vals: dict[str, str] = {}
    for el in pm.iter():
        tag = _local(el.tag)
        if tag == "Data" and el.get("name"):
            vals[str(el.get("name"))] = (_child_text(el, "value") or "").strip()
        elif tag == "SimpleData" and el.get("name"):
            vals[str(el.get("name"))] = (el.text or "").strip()
    return vals


def _coords(el: ET.Element | None, where: str) -> list[tuple[float, float]]:
    text = "" if el is None else " ".join(c.text or "" for c in el.iter() if _local(c.tag) == "coordinates")
    pts = []
    for tup in text.split():
        parts = tup.split(",")
        try:
            lon, lat = float(parts[0]), float(parts[1])
        except (IndexError, ValueError):
            raise GeodataError(f"{where}: malformed coordinates {tup!r} (expected lon,lat[,alt])") from None
        pts.append((lon, lat))
    return pts


def _polygon(el: ET.Element, where: str) -> Polygon:
    outer = None
    holes = []
    for c in el:
        tag = _local(c.tag)
        if tag == "outerBoundaryIs":
            outer = _coords(c, where)
        elif tag == "innerBoundaryIs":
            holes.append(_coords(c, where))
    if outer is None or len(outer) < 3:
        raise GeodataError(f"{where}: a Polygon without an outer boundary of 3 or more points")
    return Polygon(outer, [h for h in holes if len(h) >= 3])


def _geometries(pm: ET.Element, where: str) -> list[Any]:
    polys: list[Polygon] = []
    points: list[Point] = []
    for el in pm.iter():
        tag = _local(el.tag)
        if tag == "Polygon":
            polys.append(_polygon(el, where))
        elif tag == "Point":
            pts = _coords(el, where)
            if len(pts) != 1:
                raise GeodataError(f"{where}: a Point needs one lon,lat")
            points.append(Point(pts[0]))
    out: list[Any] = []
    if polys:
        out.append(polys[0] if len(polys) == 1 else MultiPolygon(polys))
    out.extend(points)
    for g in out:
        x0, y0, x1, y1 = g.bounds
        if x0 < -180 or x1 > 180 or y0 < -90 or y1 > 90:
            raise GeodataError(f"{where}: coordinates ({x0:g}, {y0:g}) are not longitude/latitude degrees")
    return out
