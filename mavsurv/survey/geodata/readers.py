"""Read areas, no-fly zones and targets from GeoJSON, KML/KMZ, CSV, QGC ``.plan``, Shapefile and GeoPackage.

:func:`read_features` picks the reader by the file's suffix and returns every shape
as a :class:`~mavsurv.survey.geodata.features.Feature` in WGS-84 lon/lat.  Formats:

* GeoJSON (RFC 7946, WGS-84): Feature, FeatureCollection or a bare geometry; Polygon,
  MultiPolygon (holes kept), Point (``name``, ``weight``, and ``radius_m`` for a circle);
* KML / KMZ (:mod:`~mavsurv.survey.geodata.kml`);
* CSV with a header ``lat,lon[,name,weight,radius_m]`` (points, or circles with a radius);
* QGroundControl ``.plan``: geofence polygons and circles (``inclusion`` kept), rally points;
* Shapefile, GeoPackage (:mod:`~mavsurv.survey.geodata.gis`, the ``gis`` extra).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Mapping
from typing import Any

import shapely
from shapely.geometry import Point, Polygon, shape

from mavsurv.survey.geodata.features import Feature, GeodataError, parse_radius, parse_weight

SUFFIXES = (".geojson", ".json", ".kml", ".kmz", ".csv", ".plan", ".shp", ".gpkg")
"""The file kinds understood, by suffix."""


def read_features(path: str | os.PathLike[str]) -> list[Feature]:
    """Every shape in the file, in file order (refused with one line when unreadable or empty)."""
    p = os.fspath(path)
    suffix = os.path.splitext(p)[1].lower()
    if suffix not in SUFFIXES:
        raise GeodataError(f"{p}: unknown kind of file '{suffix}' (give one of {', '.join(SUFFIXES)})")
    if suffix in (".shp", ".gpkg"):
        from mavsurv.survey.geodata.gis import read_gis

        feats = read_gis(p)
    else:
        try:
            data = open(p, "rb").read()  # noqa: SIM115 - closed by the garbage collector at once
        except OSError as exc:
            raise GeodataError(f"{p}: cannot read: {exc.strerror or exc}") from None
        if not data.strip():
            raise GeodataError(f"{p}: the file is empty")
        if suffix in (".kml", ".kmz"):
            from mavsurv.survey.geodata.kml import read_kml

            feats = read_kml(p, data, kmz=suffix == ".kmz")
        else:
            try:
                text = data.decode("utf-8-sig")
            except UnicodeDecodeError as exc:
                raise GeodataError(f"{p}: not UTF-8 text (byte {exc.start})") from None
            if suffix == ".csv":
                feats = _read_csv(p, text)
            else:
                try:
                    obj = json.loads(text)
                except json.JSONDecodeError as exc:
                    raise GeodataError(f"{p}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
                feats = _read_qgc_plan(p, obj) if suffix == ".plan" else _read_geojson(p, obj)
    if not feats:
        raise GeodataError(f"{p}: no features in the file")
    return feats


# -- GeoJSON -----------------------------------------------------------------------------
def _read_geojson(path: str, obj: Any) -> list[Feature]:
    if not isinstance(obj, Mapping) or "type" not in obj:
        raise GeodataError(f"{path}: not GeoJSON (no 'type')")
    if obj["type"] == "FeatureCollection":
        items = obj.get("features")
        if not isinstance(items, list):
            raise GeodataError(f"{path}: 'features' is not a list")
    elif obj["type"] == "Feature":
        items = [obj]
    else:
        items = [{"type": "Feature", "geometry": obj, "properties": {}}]
    out: list[Feature] = []
    for i, item in enumerate(items):
        props = item.get("properties") if isinstance(item, Mapping) else None
        props = props if isinstance(props, Mapping) else {}
        name = str(props.get("name", "") or "")
        where = f"{path}: feature {i}" + (f" '{name}'" if name else "")
        geo = item.get("geometry") if isinstance(item, Mapping) else None
        if geo is None:
            continue  # RFC 7946 allows unlocated features
        try:
            geom = shape(geo)
        except Exception as exc:  # shapely raises several kinds for malformed coordinates
            raise GeodataError(f"{where}: malformed geometry ({exc})") from None
        out.extend(_split(path, i, name, geom, weight=parse_weight(props.get("weight"), where),
                          radius_m=parse_radius(props.get("radius_m"), where)))
    return out


def _split(path: str, index: int, name: str, geom: Any, *, weight: float = 1.0,
           radius_m: float | None = None, inclusion: bool | None = None, line: int | None = None) -> list[Feature]:
    """One feature per polygon/point (a MultiPoint or GeometryCollection becomes several)."""
    if geom.geom_type in ("MultiPoint", "GeometryCollection"):
        return [f for g in geom.geoms for f in _split(path, index, name, g, weight=weight, radius_m=radius_m,
                                                       inclusion=inclusion, line=line)]
    if geom.is_empty:
        return []
    if geom.geom_type not in ("Polygon", "MultiPolygon", "Point"):
        return []  # lines and the like: neither an area nor a target
    _check_degrees(path, index, name, geom)
    return [Feature(source=path, index=index, name=name, geometry=geom, weight=weight, radius_m=radius_m,
                    inclusion=inclusion, line=line)]


def _check_degrees(path: str, index: int, name: str, geom: Any) -> None:
    x0, y0, x1, y1 = geom.bounds
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x0 < -180 or x1 > 180 or y0 < -90 or y1 > 90:
        label = f"{path}: feature {index}" + (f" '{name}'" if name else "")
        raise GeodataError(f"{label}: coordinates ({x0:g}, {y0:g}) are not longitude/latitude degrees "
                           "(a projected CRS? give WGS-84, or a Shapefile with its .prj)")


# -- CSV ---------------------------------------------------------------------------------
def _read_csv(path: str, text: str) -> list[Feature]:
    reader = csv.DictReader(io.StringIO(text))
    fields = {(f or "").strip().lower(): f for f in reader.fieldnames or []}
    if "lat" not in fields or "lon" not in fields:
        raise GeodataError(f"{path}: line 1: the header needs 'lat' and 'lon' columns "
                           f"(found {', '.join(f for f in fields if f) or 'none'})")
    out: list[Feature] = []
    for i, row in enumerate(reader):
        line = reader.line_num
        def col(key: str, row: dict[str | Any, str | Any] = row) -> str:
            val = row.get(fields[key]) if key in fields else None
            return (val or "").strip() if isinstance(val, str) else ""
        name = col("name")
        where = f"{path}: feature {i}" + (f" '{name}'" if name else "") + f" (line {line})"
        try:
            lat, lon = float(col("lat")), float(col("lon"))
        except ValueError:
            raise GeodataError(f"{where}: lat {col('lat')!r}, lon {col('lon')!r} are not numbers") from None
        if not (math.isfinite(lat) and math.isfinite(lon)):
            raise GeodataError(f"{where}: lat {col('lat')!r}, lon {col('lon')!r} are not numbers")
        if not (-90 < lat < 90 and -180 <= lon <= 180):
            raise GeodataError(f"{where}: ({lat:g}, {lon:g}) is not a latitude, longitude")
        out.append(Feature(source=path, index=i, name=name, geometry=Point(lon, lat),
                           weight=parse_weight(col("weight"), where),
                           radius_m=parse_radius(col("radius_m"), where), line=line))
    return out


# -- QGroundControl .plan ----------------------------------------------------------------
def _latlon_pair(val: Any, where: str) -> tuple[float, float]:
    ok = isinstance(val, list) and len(val) >= 2 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in val[:2])
    if not ok:
        raise GeodataError(f"{where}: expected [lat, lon], got {val!r}")
    return float(val[0]), float(val[1])


def _read_qgc_plan(path: str, obj: Any) -> list[Feature]:
    if not isinstance(obj, Mapping) or obj.get("fileType") != "Plan":
        raise GeodataError(f"{path}: not a QGroundControl plan (fileType is not 'Plan')")
    fence = obj.get("geoFence") or {}
    out: list[Feature] = []
    index = 0
    for poly in fence.get("polygons", []) or []:
        where = f"{path}: feature {index}"
        pts = [_latlon_pair(p, where) for p in (poly.get("polygon") or [])]
        if len(pts) < 3:
            raise GeodataError(f"{where}: a fence polygon needs at least 3 vertices, got {len(pts)}")
        geom = Polygon([(lon, lat) for lat, lon in pts])
        out.extend(_split(path, index, "", geom, inclusion=bool(poly.get("inclusion", True))))
        index += 1
    for circ in fence.get("circles", []) or []:
        where = f"{path}: feature {index}"
        c = circ.get("circle") or {}
        lat, lon = _latlon_pair(c.get("center"), where)
        radius = parse_radius(c.get("radius"), where)
        if radius is None:
            raise GeodataError(f"{where}: a fence circle needs a radius")
        out.extend(_split(path, index, "", Point(lon, lat), radius_m=radius,
                          inclusion=bool(circ.get("inclusion", True))))
        index += 1
    rally = obj.get("rallyPoints") or {}
    for k, pt in enumerate(rally.get("points", []) or []):
        lat, lon = _latlon_pair(pt, f"{path}: feature {index}")
        out.extend(_split(path, index, f"R{k + 1}", Point(lon, lat)))
        index += 1
    return out


def polygons(feats: list[Feature]) -> list[Feature]:
    """The polygon features."""
    return [f for f in feats if f.is_polygon]


def union_lonlat(feats: list[Feature]) -> Any:
    """The union of the features' polygons (lon/lat)."""
    return shapely.union_all([f.geometry for f in feats])
