"""Round trip: the Hofmatt site, planned and exported, reads back through ``site build``'s readers unchanged.

``mavsurv plan --out`` and ``mavsurv export route.json --format geojson|kml`` write the
map's area, no-fly zones and targets beside the mission (mavsurv/mission/formats/site_shapes.py).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import shapely
from click.testing import CliRunner
from shapely.geometry import Point

from mavsurv.cli import main
from mavsurv.mission.formats.site_shapes import CIRCLE_VERTICES
from mavsurv.planning.route import Route
from mavsurv.survey import SurveyMap
from mavsurv.survey.geodata import read_features
from mavsurv.survey.site_cells import to_grid_frame
from mavsurv.survey.site_shapes import SiteShapes, Zone

SITE = Path(__file__).resolve().parents[2] / "missions" / "sites"
KML = "{http://www.opengis.net/kml/2.2}"


@pytest.fixture(scope="module")
def planned(hofmatt_yaml, tmp_path_factory):
    """``plan --out DIR`` on the built Hofmatt map, then ``export`` of its route.json to GeoJSON and KML."""
    out = tmp_path_factory.mktemp("plan")
    run = CliRunner().invoke(main, ["plan", "--grid", str(hofmatt_yaml), "-q", "--out", str(out / "p")])
    assert run.exit_code == 0, run.output
    smap = Route.read(out / "p" / "route.json").survey_map
    files = {"plan-geojson": out / "p" / f"{smap.name}.geojson", "plan-kml": out / "p" / f"{smap.name}.kml"}
    for fmt in ("geojson", "kml"):
        files[f"export-{fmt}"] = out / f"x.{fmt}"
        run = CliRunner().invoke(main, ["export", str(out / "p" / "route.json"), "--format", fmt,
                                        "-o", str(files[f"export-{fmt}"])])
        assert run.exit_code == 0, run.output
        assert "site: area, 2 no-fly zones, 12 targets" in run.output
    return smap, files


def _site_indices(path: Path) -> dict[int, str]:
    """Feature index (as the readers count) -> role, for the site's own features."""
    if path.suffix == ".geojson":
        feats = json.loads(path.read_text())["features"]
        return {i: f["properties"]["featureType"] for i, f in enumerate(feats)
                if f["properties"]["featureType"].startswith("site")}
    root = ET.fromstring(path.read_text())
    marks = list(root.iter(f"{KML}Placemark"))
    (folder,) = [f for f in root.iter(f"{KML}Folder") if f.find(f"{KML}name").text == "site"]
    mine = {id(pm) for pm in folder.iter(f"{KML}Placemark")}
    return {i: "site" for i, pm in enumerate(marks) if id(pm) in mine}


def _norm(geom):
    return shapely.normalize(geom)


@pytest.mark.parametrize("which", ["plan-geojson", "plan-kml", "export-geojson", "export-kml"])
def test_area_zones_and_targets_read_back_equal(planned, which):
    smap, files = planned
    roles = _site_indices(files[which])
    feats = [f for f in read_features(files[which]) if f.index in roles]
    shapes = smap.shapes
    assert shapes is not None
    polys = [f for f in feats if f.is_polygon]
    circles = [f for f in feats if f.is_circle]
    points = [f for f in feats if f.is_point]
    # the area and the farmyard (its pond a hole): the very coordinates the map holds
    area, yard = polys[0], polys[1]
    assert (area.name, yard.name) == ("area", shapes.zones[0].name)
    assert yard.name.startswith("farmyard")
    assert shapely.equals_exact(_norm(area.geometry), _norm(shapes.area_lonlat()), tolerance=0.0)
    assert shapely.equals_exact(_norm(yard.geometry), _norm(shapes.zones[0].lonlat()), tolerance=0.0)
    assert len(yard.geometry.interiors) == 1
    # and those of the files the site was drawn in, to 1e-7 degree
    drawn_area = read_features(SITE / "hofmatt-area.kml")[0].geometry
    drawn_yard = read_features(SITE / "hofmatt-farmyard.geojson")[0].geometry
    assert shapely.equals_exact(_norm(area.geometry), _norm(drawn_area), tolerance=1e-7)
    assert shapely.equals_exact(_norm(yard.geometry), _norm(drawn_yard), tolerance=1e-7)
    # the mast: the exact circle (centre and radius), and its outline polygon on the circle
    (mast,) = circles
    (drawn_mast,) = read_features(SITE / "hofmatt-mast.plan")
    assert mast.radius_m == drawn_mast.radius_m == 45.0
    assert mast.geometry.distance(drawn_mast.geometry) < 1e-7
    lat, lon, r = shapes.zones[1].circle
    assert (mast.geometry.y, mast.geometry.x) == (lat, lon)
    (outline,) = polys[2:]
    ring = list(outline.geometry.exterior.coords)
    assert len(ring) == CIRCLE_VERTICES + 1
    centre = to_grid_frame(Point(lon, lat), smap.grid)
    for x, y in ring:
        p = to_grid_frame(Point(x, y), smap.grid)
        assert abs(p.distance(centre) - r) < 1e-6
    # the 12 targets: names, weights, at their cells' centres (1e-7 degree), snapping back to the same cells
    assert [(f.name, f.weight) for f in points] == [(t.name, t.weight) for t in smap.targets]
    assert len(points) == 12
    for f, t in zip(points, smap.targets, strict=True):
        lat_c, lon_c = smap.grid.cell_to_latlon(t.cell)
        assert abs(f.geometry.y - lat_c) < 1e-7 and abs(f.geometry.x - lon_c) < 1e-7
        assert smap.grid.latlon_to_cell(f.geometry.y, f.geometry.x) == t.cell


def test_the_shapes_read_back_give_the_same_no_fly_cells(planned):
    """Zones read back from the export (the circle's outline included) mark exactly the map's no-fly cells."""
    smap, files = planned
    roles = _site_indices(files["export-geojson"])
    feats = [f for f in read_features(files["export-geojson"]) if f.index in roles]
    polys = [f for f in feats if f.is_polygon]
    (mast,) = [f for f in feats if f.is_circle]

    def ring(coords):
        return tuple((y, x) for x, y in list(coords)[:-1])

    area = polys[0].geometry
    zones = [Zone(name=p.name, polygon=ring(p.geometry.exterior.coords),
                  holes=tuple(ring(h.coords) for h in p.geometry.interiors)) for p in polys[1:]]
    zones.append(Zone(name="mast", circle=(mast.geometry.y, mast.geometry.x, float(mast.radius_m))))
    back = SiteShapes(area=ring(area.exterior.coords), area_holes=tuple(ring(h.coords) for h in area.interiors),
                      zones=tuple(zones))
    again = back.no_fly_cells(smap.grid, smap.no_fly_margin_m)
    assert again == smap.no_fly and len(again) == 198


def test_the_geojson_is_rfc7946_and_kml_is_in_a_site_folder(planned):
    smap, files = planned
    doc = json.loads(files["export-geojson"].read_text())
    site = [f for f in doc["features"] if f["properties"]["featureType"].startswith("site")]
    assert [f["properties"]["featureType"] for f in site] == (
        ["siteArea", "siteNoFly", "siteNoFly", "siteNoFlyOutline"] + ["siteTarget"] * 12)

    def signed(ring):
        return sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(ring, ring[1:], strict=False))

    yard = site[1]["geometry"]["coordinates"]
    assert signed(yard[0]) > 0 and signed(yard[1]) < 0  # outer ring counter-clockwise, hole clockwise
    assert site[2]["properties"]["radius_m"] == 45.0 and site[2]["geometry"]["type"] == "Point"
    gate = site[4]["properties"]
    assert (gate["name"], gate["weight"], gate["cell"]) == ("gate", 3.0, [1, 10])
    root = ET.fromstring(files["export-kml"].read_text())
    (folder,) = [f for f in root.iter(f"{KML}Folder") if f.find(f"{KML}name").text == "site"]
    names = [pm.find(f"{KML}name").text for pm in folder.iter(f"{KML}Placemark")]
    assert names == ["area", *(z.name for z in smap.shapes.zones), *(t.name for t in smap.targets)]
    assert SurveyMap.from_dict(smap.to_dict()).no_fly == smap.no_fly


def test_a_mission_file_or_a_plain_format_gets_no_site(planned, tmp_path):
    """A .plan has no map to export; a .plan from route.json is unchanged by the map."""
    _, files = planned
    plan = files["plan-geojson"].with_suffix(".plan")
    out = tmp_path / "m.geojson"
    run = CliRunner().invoke(main, ["export", str(plan), "--format", "geojson", "-o", str(out)])
    assert run.exit_code == 0, run.output
    assert "site:" not in run.output
    assert not [f for f in json.loads(out.read_text())["features"]
                if f["properties"]["featureType"].startswith("site")]
    route = files["plan-geojson"].parent / "route.json"
    run = CliRunner().invoke(main, ["export", str(route), "--format", "plan", "-o", str(tmp_path / "r.plan")])
    assert run.exit_code == 0 and "site:" not in run.output
    assert (tmp_path / "r.plan").read_text() == plan.read_text()


def test_a_map_of_cells_only_exports_its_targets(tmp_path):
    """The bundled paper map has no real shapes: its export holds the targets, at their cells' centres."""
    route = Path(__file__).resolve().parents[2] / "missions" / "paper-6x6" / "route.json"
    smap = Route.read(route).survey_map
    assert smap.shapes is None
    out = tmp_path / "paper.geojson"
    run = CliRunner().invoke(main, ["export", str(route), "--format", "geojson", "-o", str(out)])
    assert run.exit_code == 0, run.output
    assert run.output.rstrip().endswith(f"; site: {smap.n_targets} targets)")
    back = {f.index: f for f in read_features(out)}
    site = [(i, f) for i, f in enumerate(json.loads(out.read_text())["features"])
            if f["properties"]["featureType"].startswith("site")]
    assert [f["properties"]["featureType"] for _, f in site] == ["siteTarget"] * smap.n_targets
    for (i, _), t in zip(site, smap.targets, strict=True):
        lat, lon = smap.grid.cell_to_latlon(t.cell)
        assert (back[i].name, back[i].weight) == (t.name, t.weight)
        assert (back[i].geometry.y, back[i].geometry.x) == (lat, lon)
