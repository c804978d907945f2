"""GeoJSON export (RFC 7946): the flight path, a point per waypoint, the fence polygons.

Positions are ``[longitude, latitude, altitude]`` with altitudes above mean sea
level (relative items get the home altitude added), as QGC's GeoJSON export
does.  Every feature has a ``featureType`` property: ``flightPath``, ``home``,
``waypoint``, ``loop`` (the waypoints a DO_JUMP repeats, with ``jump_seq``,
``target_seq`` and ``repeat``), ``roi`` (a camera region of interest), ``payload`` (another camera or
gimbal item, at the position where it runs), ``fence`` (polygons: closed counter-clockwise rings; circles:
a point with ``radius_m``), ``fenceReturn`` or ``rally``; with the map, also ``siteArea``, ``siteNoFly``,
``siteNoFlyOutline`` and ``siteTarget`` (:mod:`.site_shapes`).  Export only.
"""

from __future__ import annotations

import json
import math
from typing import Any

from mavsurv.mission.items import MavCmd, Mission
from mavsurv.survey.survey_map import SurveyMap

from ._common import command_name
from ._geo import amsl_m, ccw_ring, fence_shapes, flight_path, loop_blocks, payload_points, waypoint_items
from .site_shapes import geojson_features


def _n(v: float) -> float | None:
    return None if math.isnan(v) else v


def _feature(geometry: dict[str, Any], **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": props}


def to_dict(mission: Mission, site: SurveyMap | None = None) -> dict[str, Any]:
    """The FeatureCollection as a plain mapping; with ``site``, its area, zones and targets last (site_shapes)."""
    features = [
        _feature(
            {"type": "LineString", "coordinates": [[p.lon_deg, p.lat_deg, p.alt_amsl_m] for p in flight_path(mission)]},
            featureType="flightPath", name=mission.name, autopilot=mission.autopilot,
        ),
        _feature(
            {"type": "Point", "coordinates": [mission.home_lon_deg, mission.home_lat_deg, mission.home_alt_m]},
            featureType="home", altitude_amsl_m=mission.home_alt_m,
        ),
    ]
    for it in waypoint_items(mission):
        features.append(
            _feature(
                {"type": "Point", "coordinates": [it.lon_deg, it.lat_deg, amsl_m(mission, it)]},
                featureType="waypoint", seq=it.seq, command=it.command, command_name=command_name(it.command),
                frame=it.frame, altitude_m=_n(it.z), altitude_amsl_m=_n(amsl_m(mission, it)),
                param1=_n(it.param1), param2=_n(it.param2),
            )
        )
    for it, at in payload_points(mission):
        features.append(
            _feature(
                {"type": "Point", "coordinates": [at.lon_deg, at.lat_deg, at.alt_amsl_m]},
                featureType="roi" if it.command == MavCmd.DO_SET_ROI_LOCATION else "payload",
                seq=it.seq, command=it.command, command_name=command_name(it.command),
                param1=_n(it.param1), param2=_n(it.param2), param3=_n(it.param3), param4=_n(it.param4),
            )
        )
    for jump, block in loop_blocks(mission):  # a patrol loop: the waypoints DO_JUMP repeats
        features.append(_feature(
            {"type": "LineString", "coordinates": [[it.lon_deg, it.lat_deg, amsl_m(mission, it)] for it in block]},
            featureType="loop", jump_seq=jump.seq, target_seq=int(jump.param1), repeat=int(jump.param2),
        ))
    for kind, inclusion, group in fence_shapes(mission):
        if kind == "polygon":
            ring = ccw_ring([(g.lon_deg, g.lat_deg) for g in group])
            geom: dict[str, Any] = {"type": "Polygon", "coordinates": [[list(p) for p in ring]]}
            features.append(_feature(geom, featureType="fence", inclusion=inclusion, first_seq=group[0].seq))
        elif kind == "circle":
            g = group[0]
            geom = {"type": "Point", "coordinates": [g.lon_deg, g.lat_deg]}
            features.append(
                _feature(geom, featureType="fence", inclusion=inclusion, radius_m=g.param1, first_seq=g.seq)
            )
        else:
            g = group[0]
            point = {"type": "Point", "coordinates": [g.lon_deg, g.lat_deg]}
            features.append(_feature(point, featureType="fenceReturn"))
    for r in mission.rally:
        features.append(
            _feature({"type": "Point", "coordinates": [r.lon_deg, r.lat_deg, mission.home_alt_m + r.z]},
                     featureType="rally", seq=r.seq)
        )
    if site is not None:
        features += geojson_features(site)
    return {"type": "FeatureCollection", "features": features}


def dumps(mission: Mission, site: SurveyMap | None = None) -> str:
    """GeoJSON text of ``mission`` (and of the ``site`` it flies over)."""
    return json.dumps(to_dict(mission, site), indent=2, allow_nan=False) + "\n"
