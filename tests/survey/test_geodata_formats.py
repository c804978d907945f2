"""Every geodata format site build reads gives the same shapes in WGS-84 lon/lat."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pymap3d
import pyogrio
import pyproj
import pytest
import shapely
from shapely.geometry import Point, Polygon

from mavsurv.survey.geodata import GeodataError, read_features
from mavsurv.survey.grid import GeoGrid
from mavsurv.survey.site_cells import lonlat_to_enu

LAT0, LON0 = 47.0, 8.0


def ll(e: float, n: float) -> tuple[float, float]:
    """(lon, lat) of a point e, n metres from (47, 8)."""
    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, LAT0, LON0, 0.0)
    return (float(lon), float(lat))


OUTER = [(0.0, 0.0), (300.0, 0.0), (300.0, 150.0), (0.0, 150.0)]
HOLE = [(100.0, 50.0), (100.0, 100.0), (200.0, 100.0), (200.0, 50.0)]
EXPECTED = Polygon([ll(*p) for p in OUTER], [[ll(*p) for p in HOLE]])


def _same(geom) -> None:
    assert geom.geom_type == "Polygon"
    a = lonlat_to_enu(geom, LAT0, LON0)
    b = lonlat_to_enu(EXPECTED, LAT0, LON0)
    assert len(a.interiors) == 1
    assert a.hausdorff_distance(b) < 0.001  # metres: the same shape to a millimetre


def _kml_ring(pts) -> str:
    return " ".join(f"{x:.9f},{y:.9f},0" for x, y in [*pts, pts[0]])


def test_geojson_polygon_with_hole_and_point_properties(tmp_path):
    p = tmp_path / "a.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "field"}, "geometry": {"type": "Polygon", "coordinates": [
            [list(ll(*q)) for q in [*OUTER, OUTER[0]]], [list(ll(*q)) for q in [*HOLE, HOLE[0]]]]}},
        {"type": "Feature", "properties": {"name": "mast", "radius_m": 25}, "geometry": {
            "type": "Point", "coordinates": list(ll(10, 10))}},
        {"type": "Feature", "properties": {"name": "gate", "weight": "2.5"}, "geometry": {
            "type": "Point", "coordinates": list(ll(20, 10))}},
    ]}))
    field, mast, gate = read_features(p)
    _same(field.geometry)
    assert (field.index, field.name) == (0, "field")
    assert mast.is_circle and mast.radius_m == 25.0
    assert gate.is_point and gate.weight == 2.5 and gate.label() == f"{p}: feature 2 'gate'"


def test_geojson_multipolygon_and_bare_geometry(tmp_path):
    p = tmp_path / "m.geojson"
    sq = [[list(ll(x, y)) for x, y in [(0, 0), (10, 0), (10, 10), (0, 10), (0, 0)]]]
    p.write_text(json.dumps({"type": "MultiPolygon", "coordinates": [sq, [[[c[0] + 0.01, c[1]] for c in sq[0]]]]}))
    (f,) = read_features(p)
    assert f.geometry.geom_type == "MultiPolygon" and len(f.geometry.geoms) == 2


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><Folder><name>site</name><Folder>
 <Placemark><name>field</name><Polygon>
  <outerBoundaryIs><LinearRing><coordinates>{outer}</coordinates></LinearRing></outerBoundaryIs>
  <innerBoundaryIs><LinearRing><coordinates>{hole}</coordinates></LinearRing></innerBoundaryIs>
 </Polygon></Placemark>
 <Placemark><name>two sheds</name><MultiGeometry>
  <Polygon><outerBoundaryIs><LinearRing><coordinates>{shed1}</coordinates></LinearRing></outerBoundaryIs></Polygon>
  <Polygon><outerBoundaryIs><LinearRing><coordinates>{shed2}</coordinates></LinearRing></outerBoundaryIs></Polygon>
 </MultiGeometry></Placemark>
 <Placemark><name>gate</name><ExtendedData><Data name="weight"><value>3</value></Data></ExtendedData>
  <Point><coordinates>{gate}</coordinates></Point></Placemark>
</Folder></Folder></Document></kml>
"""


def _kml_text() -> str:
    shed = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    return KML.format(outer=_kml_ring([ll(*p) for p in OUTER]), hole=_kml_ring([ll(*p) for p in HOLE]),
                      shed1=_kml_ring([ll(*p) for p in shed]), shed2=_kml_ring([ll(x + 50, y) for x, y in shed]),
                      gate="{:.9f},{:.9f}".format(*ll(5, 5)))


@pytest.mark.parametrize("kmz", [False, True])
def test_kml_and_kmz_polygons_holes_multigeometry_folders_extended_data(tmp_path, kmz):
    if kmz:
        p = tmp_path / "site.kmz"
        with zipfile.ZipFile(p, "w") as z:
            z.writestr("doc.kml", _kml_text())
    else:
        p = tmp_path / "site.kml"
        p.write_text(_kml_text())
    field, sheds, gate = read_features(p)
    _same(field.geometry)
    assert sheds.geometry.geom_type == "MultiPolygon" and sheds.name == "two sheds" and sheds.index == 1
    assert gate.is_point and gate.weight == 3.0


def test_csv_points_with_names_weights_and_lines(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("Name,Lat,Lon,Weight\ngate,47.001,8.002,2\n,47.0015,8.0025,\n")
    a, b = read_features(p)
    assert (a.name, a.weight, a.geometry.x, a.geometry.y, a.line) == ("gate", 2.0, 8.002, 47.001, 2)
    assert (b.name, b.weight, b.line) == ("", 1.0, 3)
    p.write_text("x,y\n1,2\n")
    with pytest.raises(GeodataError, match=r"line 1: the header needs 'lat' and 'lon' columns \(found x, y\)"):
        read_features(p)


def test_qgc_plan_fence_polygons_circles_and_rally_points(tmp_path):
    p = tmp_path / "f.plan"
    p.write_text(json.dumps({"fileType": "Plan", "version": 1, "geoFence": {"version": 2, "polygons": [
        {"inclusion": True, "version": 1, "polygon": [[lat, lon] for lon, lat in (ll(*q) for q in OUTER)]},
        {"inclusion": False, "version": 1, "polygon": [[lat, lon] for lon, lat in (ll(*q) for q in HOLE)]}],
        "circles": [{"inclusion": False, "version": 1, "circle": {"center": [ll(50, 50)[1], ll(50, 50)[0]],
                                                                  "radius": 12.5}}]},
        "rallyPoints": {"version": 2, "points": [[ll(5, 5)[1], ll(5, 5)[0], 30.0]]}}))
    area, zone, circle, rally = read_features(p)
    assert area.inclusion is True and zone.inclusion is False
    assert shapely.equals_exact(area.geometry, Polygon([ll(*q) for q in OUTER]), 1e-9)
    assert circle.is_circle and circle.radius_m == 12.5 and circle.inclusion is False
    assert rally.is_point and rally.name == "R1"


def _write_utm(path, *, with_crs: bool = True, driver: str = "ESRI Shapefile") -> pyproj.Transformer:
    utm = pyproj.CRS.from_epsg(32632)  # UTM zone 32N, where (47 N, 8 E) lies
    to_utm = pyproj.Transformer.from_crs(4326, utm, always_xy=True)
    poly = shapely.transform(EXPECTED, lambda xy: np.column_stack(to_utm.transform(xy[:, 0], xy[:, 1])))
    pyogrio.raw.write(path, np.array([shapely.to_wkb(poly)], dtype=object), [np.array(["field"], dtype=object)],
                  ["name"], geometry_type="Polygon", crs=utm.to_wkt() if with_crs else None, driver=driver)
    return to_utm


def test_shapefile_in_utm_is_reprojected_to_wgs84(tmp_path):
    p = tmp_path / "field.shp"
    _write_utm(p)
    assert (tmp_path / "field.prj").exists()
    (f,) = read_features(p)
    assert f.name == "field"
    _same(f.geometry)


def test_geopackage_in_utm_is_reprojected_to_wgs84(tmp_path):
    p = tmp_path / "field.gpkg"
    _write_utm(p, driver="GPKG")
    (f,) = read_features(p)
    _same(f.geometry)


def test_shapefile_in_utm_without_its_prj_is_refused(tmp_path):
    p = tmp_path / "field.shp"
    _write_utm(p)
    (tmp_path / "field.prj").unlink()
    with pytest.raises(GeodataError) as exc:
        read_features(p)
    assert str(exc.value) == (f"{p}: feature 0: coordinates (423975, 5205646) are projected but the file has no CRS "
                              "(a Shapefile without its .prj); put the .prj beside it")


def test_the_frame_is_the_planners_tangent_plane():
    grid = GeoGrid(lat_deg=LAT0, lon_deg=LON0, alt_m=0.0, cell_size_m=10.0, rows=2, cols=2)
    lon, lat = ll(3000.0, -4000.0)
    got = lonlat_to_enu(Point(lon, lat), LAT0, LON0)
    e, n = grid.latlon_to_enu(lat, lon)
    assert abs(got.x - e) < 1e-6 and abs(got.y - n) < 1e-6


def test_without_pyogrio_a_shapefile_is_one_line_naming_the_extra(tmp_path, monkeypatch):
    p = tmp_path / "field.shp"
    _write_utm(p)
    monkeypatch.setitem(__import__("sys").modules, "pyogrio", None)  # as if the gis extra were not installed
    with pytest.raises(GeodataError) as exc:
        read_features(p)
    assert str(exc.value) == f"{p}: reading Shapefile/GeoPackage needs pyogrio: pip install 'mavsurv[gis]'"
