"""Geometry shared by the map-oriented exports (GeoJSON, KML, PNG): flight path and shapes."""

from __future__ import annotations

from dataclasses import dataclass

from mavsurv.mission.fence import split_polygons
from mavsurv.mission.items import MavCmd, MavFrame, Mission, MissionItem

#: Commands that move the vehicle to their position (drawn on the flight path).
PATH_COMMANDS = frozenset(
    {
        MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND, MavCmd.NAV_LOITER_UNLIM,
        MavCmd.NAV_LOITER_TURNS, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_LOITER_TO_ALT,
        MavCmd.NAV_VTOL_TAKEOFF, MavCmd.NAV_VTOL_LAND,
    }
)
_RELATIVE = frozenset({MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_TERRAIN_ALT_INT})


@dataclass(frozen=True, slots=True, kw_only=True)
class PathPoint:
    """One vertex of the drawn flight path."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    item: MissionItem | None  # None for the home position


def amsl_m(mission: Mission, it: MissionItem) -> float:
    """An item's altitude above mean sea level (terrain frames approximated as relative to home)."""
    return mission.home_alt_m + it.z if it.frame in _RELATIVE else it.z


def mission_body(mission: Mission) -> tuple[MissionItem, ...]:
    """The items without ArduPilot's home slot."""
    return mission.items[1:] if mission.autopilot == "ardupilot" else mission.items


def waypoint_items(mission: Mission) -> list[MissionItem]:
    """Items that are positions on the path, in seq order."""
    return [it for it in mission_body(mission) if it.command in PATH_COMMANDS and it.has_position]


def flight_path(mission: Mission) -> list[PathPoint]:
    """Home, then every positional item in seq order (jumps not unrolled), then home again after an RTL."""
    home = PathPoint(
        lat_deg=mission.home_lat_deg, lon_deg=mission.home_lon_deg, alt_amsl_m=mission.home_alt_m, item=None
    )
    pts = [home]
    for it in mission_body(mission):
        if it.command in PATH_COMMANDS and it.has_position:
            pts.append(PathPoint(lat_deg=it.lat_deg, lon_deg=it.lon_deg, alt_amsl_m=amsl_m(mission, it), item=it))
        elif it.command == MavCmd.NAV_RETURN_TO_LAUNCH:
            pts.append(home)
    return pts


#: Payload commands drawn on the map exports (mavsurv.mission.payload.PAYLOAD_COMMANDS; listed here
#: too because the formats read only the model).
PAYLOAD_COMMANDS = frozenset(
    {
        MavCmd.DO_SET_ROI_LOCATION, MavCmd.DO_SET_ROI_NONE, MavCmd.IMAGE_START_CAPTURE,
        MavCmd.DO_DIGICAM_CONTROL, MavCmd.VIDEO_START_CAPTURE, MavCmd.VIDEO_STOP_CAPTURE,
        MavCmd.DO_GIMBAL_MANAGER_PITCHYAW, MavCmd.DO_MOUNT_CONTROL,
    }
)


def payload_points(mission: Mission) -> list[tuple[MissionItem, PathPoint]]:
    """Each payload item with where it acts: an ROI at its own location, the others where they run
    (the last position item before them, or home).
    """
    home = PathPoint(
        lat_deg=mission.home_lat_deg, lon_deg=mission.home_lon_deg, alt_amsl_m=mission.home_alt_m, item=None
    )
    at = home
    out = []
    for it in mission_body(mission):
        if it.command in PATH_COMMANDS and it.has_position:
            at = PathPoint(lat_deg=it.lat_deg, lon_deg=it.lon_deg, alt_amsl_m=amsl_m(mission, it), item=it)
        if it.command == MavCmd.DO_SET_ROI_LOCATION:
            out.append((it, PathPoint(lat_deg=it.lat_deg, lon_deg=it.lon_deg, alt_amsl_m=amsl_m(mission, it),
                                      item=it)))
        elif it.command in PAYLOAD_COMMANDS:
            out.append((it, at))
    return out


def fence_shapes(mission: Mission) -> list[tuple[str, bool, list[MissionItem]]]:
    """Fence shapes as ``(kind, inclusion, items)``, kind "polygon", "circle" or "return"."""
    out = []
    for cmd, group in split_polygons(mission.fence):
        if cmd in (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            out.append(("polygon", cmd == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, group))
        elif cmd in (MavCmd.NAV_FENCE_CIRCLE_INCLUSION, MavCmd.NAV_FENCE_CIRCLE_EXCLUSION):
            out.append(("circle", cmd == MavCmd.NAV_FENCE_CIRCLE_INCLUSION, group))
        else:
            out.append(("return", True, group))
    return out


def ccw_ring(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """(lon, lat) vertices as a closed counter-clockwise ring (RFC 7946's right-hand rule)."""
    area2 = sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(points, points[1:] + points[:1], strict=True))
    ring = points if area2 > 0 else points[::-1]
    return ring + ring[:1]


def loop_blocks(mission: Mission) -> list[tuple[MissionItem, list[MissionItem]]]:
    """Each DO_JUMP with the positioned items it repeats (from its target seq up to the jump)."""
    body = mission_body(mission)
    out: list[tuple[MissionItem, list[MissionItem]]] = []
    for jump in body:
        if jump.command == MavCmd.DO_JUMP:
            block = [it for it in body if jump.param1 <= it.seq < jump.seq and it.has_position]
            out.append((jump, block))
    return out
