"""GeoJSON (RFC 7946), KML and PNG exports carry the real path, waypoints and fence."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

from mavsurv.mission import formats
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.items import MavCmd

KML = "{http://www.opengis.net/kml/2.2}"


def _ring_area(ring):
    return sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(ring, ring[1:]))


def test_geojson_feature_collection(routes):
    route = routes["rotated-nofly"]
    m = build_mission(route, MissionOptions(autopilot="ardupilot"))
    doc = json.loads(formats.dumps(m, "geojson"))
    assert doc["type"] == "FeatureCollection"
    by_type = {}
    for f in doc["features"]:
        assert f["type"] == "Feature"
        by_type.setdefault(f["properties"]["featureType"], []).append(f)
    (path,) = by_type["flightPath"]
    coords = path["geometry"]["coordinates"]
    assert path["geometry"]["type"] == "LineString"
    assert coords[0] == [m.home_lon_deg, m.home_lat_deg, 11.5]  # [lon, lat, alt]: negative lon first
    assert coords[0][0] < 0 and coords[0][1] < 0
    nav = [it for it in m.items[1:] if it.command in (MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND)]
    assert len(coords) == 1 + len(nav)
    assert coords[2][2] == 11.5 + 25.0  # relative altitude + home -> AMSL
    points = by_type["waypoint"]
    assert [p["properties"]["seq"] for p in points] == [it.seq for it in nav]
    assert {p["properties"]["command"] for p in points} == {16, 21, 22}
    assert all(p["properties"]["altitude_m"] in (0.0, 25.0) for p in points)
    fences = by_type["fence"]
    assert [f["properties"]["inclusion"] for f in fences] == [True, False, False]
    for f in fences:
        ring = f["geometry"]["coordinates"][0]
        assert f["geometry"]["type"] == "Polygon" and ring[0] == ring[-1]  # closed
        assert _ring_area(ring) > 0  # counter-clockwise exterior ring (right-hand rule)
    assert len(fences[0]["geometry"]["coordinates"][0]) == 5 and len(fences[2]["geometry"]["coordinates"][0]) == 7


def test_kml_path_and_placemarks(paper_route):
    m = build_mission(paper_route, MissionOptions(loop=2))
    root = ET.fromstring(formats.dumps(m, "kml"))
    assert root.tag == f"{KML}kml"
    marks = root.iter(f"{KML}Placemark")
    names = [pm.find(f"{KML}name").text for pm in marks]
    assert names[0] == "Flight Path" and names[1] == "Home"
    wp_names = [n for n in names if n[0].isdigit()]
    assert wp_names[0] == "0 NAV_TAKEOFF" and wp_names[-1].endswith("NAV_LAND")
    # every position item, and (with the default camera "roi") the ROI set and cleared around each target
    payload = (MavCmd.DO_SET_ROI_LOCATION, MavCmd.DO_SET_ROI_NONE)
    assert len(wp_names) == sum(1 for it in m.items if it.has_position or it.command in payload)
    assert sum("DO_SET_ROI" in n for n in wp_names) == 2 * len(paper_route.survey_map.targets)
    line = root.find(f".//{KML}LineString/{KML}coordinates").text.split()
    lon, lat, alt = map(float, line[1].split(","))
    assert (lat, lon, alt) == (m.items[0].lat_deg, m.items[0].lon_deg, 518.0)
    polys = list(root.iter(f"{KML}Polygon"))
    ring = polys[0].find(f".//{KML}coordinates").text.split()
    assert len(polys) == 1 and len(ring) == 5 and ring[0] == ring[-1]


def test_png_render(paper_route, tmp_path):
    from mavsurv.mission.plot import write_png

    m = build_mission(paper_route, MissionOptions(loop=2))
    out = tmp_path / "m.png"
    write_png(out, m)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
