"""KML export: the flight path as a LineString, a Placemark per waypoint, the fence as polygons.

Written with the standard library's ``xml.etree`` (a few elements do not need
simplekml, and the core keeps no extra dependency).  Altitudes are absolute
(AMSL), like QGC's KML export.  Export only.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from mavsurv.mission.items import Mission
from mavsurv.survey.survey_map import SurveyMap

from ._common import command_name
from ._geo import amsl_m, fence_shapes, flight_path, loop_blocks, payload_points, waypoint_items
from .site_shapes import kml_folder

KML_NS = "http://www.opengis.net/kml/2.2"


def _coords(points: list[tuple[float, float, float]]) -> str:
    return " ".join(f"{lon!r},{lat!r},{alt!r}" for lon, lat, alt in points)


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    el = ET.SubElement(parent, tag, attrib)
    if text is not None:
        el.text = text
    return el


def _style(doc: ET.Element, sid: str, line: str, poly: str | None = None, width: str = "3") -> None:
    st = _sub(doc, "Style", id=sid)
    ls = _sub(st, "LineStyle")
    _sub(ls, "color", line)
    _sub(ls, "width", width)
    ps = _sub(st, "PolyStyle")
    _sub(ps, "color", poly or "00000000")
    _sub(ps, "fill", "0" if poly is None else "1")


def dumps(mission: Mission, site: SurveyMap | None = None) -> str:
    """KML text of ``mission``; with ``site``, a Folder "site" of its area, zones and targets (site_shapes)."""
    root = ET.Element("kml", xmlns=KML_NS)
    doc = _sub(root, "Document")
    _sub(doc, "name", mission.name)
    _style(doc, "path", "ff00ffff")
    _style(doc, "inclusion", "ff00ff00", None, "2")
    _style(doc, "exclusion", "ff0000ff", "400000ff", "2")

    pm = _sub(doc, "Placemark")
    _sub(pm, "name", "Flight Path")
    _sub(pm, "styleUrl", "#path")
    ls = _sub(pm, "LineString")
    _sub(ls, "tessellate", "1")
    _sub(ls, "altitudeMode", "absolute")
    _sub(ls, "coordinates", _coords([(p.lon_deg, p.lat_deg, p.alt_amsl_m) for p in flight_path(mission)]))

    wps = _sub(doc, "Folder")
    _sub(wps, "name", "Items")
    home = _sub(wps, "Placemark")
    _sub(home, "name", "Home")
    pt = _sub(home, "Point")
    _sub(pt, "altitudeMode", "absolute")
    _sub(pt, "coordinates", _coords([(mission.home_lon_deg, mission.home_lat_deg, mission.home_alt_m)]))
    # Waypoints and the camera/gimbal items (each where it acts), in mission order.
    marks = [(it, (it.lon_deg, it.lat_deg, amsl_m(mission, it)), True) for it in waypoint_items(mission)]
    marks += [(it, (at.lon_deg, at.lat_deg, at.alt_amsl_m), False) for it, at in payload_points(mission)]
    for it, where, is_wp in sorted(marks, key=lambda m: m[0].seq):
        p = _sub(wps, "Placemark")
        _sub(p, "name", f"{it.seq} {command_name(it.command)}")
        text = (f"seq {it.seq}, command {it.command}, altitude {it.z:g} m (frame {it.frame}), "
                f"param1 {it.param1:g}, param2 {it.param2:g}") if is_wp else (
                f"seq {it.seq}, command {it.command}, param1 {it.param1:g}, param2 {it.param2:g}, "
                f"param3 {it.param3:g}, param4 {it.param4:g}")
        _sub(p, "description", text)
        pt = _sub(p, "Point")
        _sub(pt, "altitudeMode", "absolute")
        _sub(pt, "coordinates", _coords([where]))

    for jump, block in loop_blocks(mission):  # a patrol loop: the waypoints DO_JUMP repeats
        lp = _sub(doc, "Placemark")
        _sub(lp, "name", f"Loop: DO_JUMP {jump.seq} -> {int(jump.param1)}, repeat {int(jump.param2)}")
        _sub(lp, "styleUrl", "#path")
        ls = _sub(lp, "LineString")
        _sub(ls, "altitudeMode", "absolute")
        _sub(ls, "coordinates", _coords([(it.lon_deg, it.lat_deg, amsl_m(mission, it)) for it in block]))

    shapes = [s for s in fence_shapes(mission) if s[0] == "polygon"]
    if shapes:
        fz = _sub(doc, "Folder")
        _sub(fz, "name", "Geofence")
        for k, (_, inclusion, group) in enumerate(shapes):
            p = _sub(fz, "Placemark")
            _sub(p, "name", f"{'Inclusion' if inclusion else 'Exclusion'} {k}")
            _sub(p, "styleUrl", "#inclusion" if inclusion else "#exclusion")
            poly = _sub(p, "Polygon")
            _sub(poly, "altitudeMode", "clampToGround")
            ring = _sub(_sub(poly, "outerBoundaryIs"), "LinearRing")
            pts = [(g.lon_deg, g.lat_deg, 0.0) for g in group]
            _sub(ring, "coordinates", _coords(pts + pts[:1]))
    if site is not None:
        kml_folder(doc, site)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
