"""QGroundControl ``.plan`` files (JSON): mission version 2, geoFence version 2, rallyPoints version 2.

Writing follows QGC's own layout: ``SimpleItem`` records with the non-INT
frames (3 = relative altitude) and latitude/longitude in degrees,
``null`` for NaN params, a ``doJumpId`` on every item and DO_JUMP ``params[0]``
holding the target's ``doJumpId``.  The home position is
``plannedHomePosition``, never an item: for ArduPilot the home slot (seq 0) is
left out on writing and put back on reading.

``doJumpId`` choice: each item's doJumpId is its sequence number *on the wire*
of the file's autopilot (PX4 from 0, ArduPilot from 1 since home is 0).  QGC
resolves DO_JUMP targets by looking the doJumpId up, so any unique labels
work there; MAVSDK's ``import_qgroundcontrol_mission`` copies ``params[0]``
verbatim into the DO_JUMP item (checked with mavsdk 4.1.0), so this choice is
the one for which both read the jump the same way.

Reading also accepts files laid out as QGC writes them: extra keys
(``Altitude``, ``AltitudeMode``, ``AMSLAltAboveTerrain``), complex items of
type ``survey`` or ``CorridorScan`` (their saved ``TransectStyleComplexItem.Items``
are flattened in place, as QGC uploads them), circles in the fence, and a
``breachReturn`` point.  Other complex items are refused with a clear error.
"""

from __future__ import annotations

import json
import math
from pathlib import PurePath
from typing import Any

from mavsurv.errors import PlanFormatError
from mavsurv.mission.builder import home_item
from mavsurv.mission.fence import split_polygons
from mavsurv.mission.items import (
    MAX_ABS_ALT_M,
    POSITION_COMMANDS,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionType,
    deg_to_e7,
    e7_to_deg,
)

from ._common import GLOBAL_FRAME_INTS, canonical_frame, check_command_frame, check_latlon, file_frame

FIRMWARE_TYPE = {"px4": 12, "ardupilot": 3}
"""MAV_AUTOPILOT numbers QGC writes as ``firmwareType``."""
_AUTOPILOT_OF = {12: "px4", 0: "px4", 3: "ardupilot"}  # 0 = generic: no home slot, like PX4
VEHICLE_TYPE_QUADROTOR = 2
ALTITUDE_MODE_RELATIVE = 1
ALTITUDE_MODE_ABSOLUTE = 2
TRANSECT_TYPES = ("survey", "CorridorScan")
#: Commands whose params 5-7 are a location: the position items plus the camera's region of interest
#: (QGC marks DO_SET_ROI_LOCATION as specifying a coordinate, and writes its altitude keys too).
_LOCATED = POSITION_COMMANDS | {MavCmd.DO_SET_ROI_LOCATION}


ALTITUDE_MODE_TERRAIN_FRAME = 4


def _altitude_mode(frame: int) -> int:
    """QGC's AltitudeMode for a frame: 1 relative, 4 terrain frame, 2 absolute (AMSL)."""
    if frame == MavFrame.GLOBAL_RELATIVE_ALT_INT:
        return ALTITUDE_MODE_RELATIVE
    if frame == MavFrame.GLOBAL_TERRAIN_ALT_INT:
        return ALTITUDE_MODE_TERRAIN_FRAME
    return ALTITUDE_MODE_ABSOLUTE


def _num_or_null(v: float) -> float | None:
    return None if math.isnan(v) else v


def _item_json(it: MissionItem, do_jump_id: int) -> dict[str, Any]:
    glob = it.frame in GLOBAL_FRAME_INTS
    p5 = e7_to_deg(it.x) if glob else float(it.x)
    p6 = e7_to_deg(it.y) if glob else float(it.y)
    params = [it.param1, it.param2, it.param3, it.param4, p5, p6, it.z]
    out: dict[str, Any] = {
        "autoContinue": bool(it.autocontinue),
        "command": it.command,
        "doJumpId": do_jump_id,
        "frame": file_frame(it.frame),
        "params": [_num_or_null(p) for p in params],
        "type": "SimpleItem",
    }
    if glob and it.command in _LOCATED:
        # QGC's extra altitude keys, written for items that carry an altitude.
        out["AMSLAltAboveTerrain"] = None
        out["Altitude"] = _num_or_null(it.z)
        out["AltitudeMode"] = _altitude_mode(it.frame)
    return out


def _latlon(it: MissionItem) -> list[float]:
    return [e7_to_deg(it.x), e7_to_deg(it.y)]


def _fence_json(fence: tuple[MissionItem, ...]) -> dict[str, Any]:
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    out: dict[str, Any] = {"circles": circles, "polygons": polygons, "version": 2}
    for cmd, group in split_polygons(fence):
        if cmd in (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            polygons.append(
                {
                    "inclusion": cmd == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                    "polygon": [_latlon(g) for g in group],
                    "version": 1,
                }
            )
        elif cmd in (MavCmd.NAV_FENCE_CIRCLE_INCLUSION, MavCmd.NAV_FENCE_CIRCLE_EXCLUSION):
            g = group[0]
            circles.append(
                {
                    "circle": {"center": _latlon(g), "radius": g.param1},
                    "inclusion": cmd == MavCmd.NAV_FENCE_CIRCLE_INCLUSION,
                    "version": 1,
                }
            )
        elif cmd == MavCmd.NAV_FENCE_RETURN_POINT:
            out["breachReturn"] = [*_latlon(group[0]), group[0].z]
        else:
            raise ValueError(f"fence command {cmd} cannot be written to a .plan.")
    return out


def dumps(mission: Mission, ground_station: str = "mavsurv") -> str:
    """The ``.plan`` text of ``mission`` (JSON, keys sorted as QGC writes them)."""
    body = mission.items[1:] if mission.autopilot == "ardupilot" else mission.items
    seqs = {it.seq for it in body}
    items = []
    for it in body:
        if it.command == MavCmd.DO_JUMP and it.param1 not in seqs:
            raise ValueError(f"item {it.seq}: DO_JUMP to seq {it.param1:g}, which a .plan cannot reference.")
        items.append(_item_json(it, do_jump_id=it.seq))
    doc = {
        "fileType": "Plan",
        "geoFence": _fence_json(mission.fence),
        "groundStation": ground_station,
        "mission": {
            "cruiseSpeed": mission.cruise_speed_m_s,
            "firmwareType": FIRMWARE_TYPE[mission.autopilot],
            "globalPlanAltitudeMode": next(
                (_altitude_mode(it.frame) for it in body if it.command in POSITION_COMMANDS), ALTITUDE_MODE_RELATIVE
            ),
            "hoverSpeed": mission.cruise_speed_m_s,
            "items": items,
            "plannedHomePosition": [mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_m],
            "vehicleType": VEHICLE_TYPE_QUADROTOR,
            "version": 2,
        },
        "rallyPoints": {"points": [[*_latlon(r), r.z] for r in mission.rally], "version": 2},
        "version": 1,
    }
    return json.dumps(doc, indent=4, sort_keys=True, allow_nan=False) + "\n"


# -- reading ---------------------------------------------------------------------------------
def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not valid JSON (write null for a missing value)")


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _obj(path: str, parent: dict[str, Any], key: str, where: str, required: bool = True) -> dict[str, Any]:
    v = parent.get(key)
    if v is None and not required:
        return {}
    if not isinstance(v, dict):
        raise PlanFormatError(path, f"'{where}{key}' missing or not an object")
    return v


def _simple_item(path: str, raw: Any, label: str) -> tuple[dict[str, Any], int | None]:
    """Validate one SimpleItem; return its MissionItem fields (no seq) and its doJumpId."""
    if not isinstance(raw, dict):
        raise PlanFormatError(path, "not an object", label)
    if raw.get("type") != "SimpleItem":
        raise PlanFormatError(path, f"type {raw.get('type')!r} not understood (SimpleItem expected)", label)
    command, frame = raw.get("command"), raw.get("frame")
    if not isinstance(command, int) or isinstance(command, bool):
        raise PlanFormatError(path, "'command' missing or not an integer", label)
    if not isinstance(frame, int) or isinstance(frame, bool):
        raise PlanFormatError(path, "'frame' missing or not an integer", label)
    check_command_frame(path, label, command, frame)
    params = raw.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise PlanFormatError(path, "'params' must be a list of 7 numbers or nulls", label)
    for k, p in enumerate(params):
        if p is not None and not _is_num(p):
            raise PlanFormatError(path, f"params[{k}] = {p!r} is not a number or null", label)
    auto = raw.get("autoContinue")
    if not isinstance(auto, bool):
        raise PlanFormatError(path, "'autoContinue' missing or not true/false", label)
    jump_id = raw.get("doJumpId")
    if jump_id is not None and (not isinstance(jump_id, int) or isinstance(jump_id, bool)):
        raise PlanFormatError(path, f"doJumpId {jump_id!r} is not an integer", label)
    vals = [math.nan if p is None else float(p) for p in params]
    frame_m = canonical_frame(frame)
    if frame_m in GLOBAL_FRAME_INTS:
        lat, lon = vals[4], vals[5]
        if command in _LOCATED and (params[4] is None or params[5] is None):
            raise PlanFormatError(path, "latitude/longitude missing (null) on a position item", label)
        if command in _LOCATED and params[6] is None:
            raise PlanFormatError(path, "altitude missing (null) on a position item", label)
        lat, lon = (0.0 if math.isnan(lat) else lat), (0.0 if math.isnan(lon) else lon)
        check_latlon(path, label, lat, lon)
        x, y = deg_to_e7(lat), deg_to_e7(lon)
    else:
        x, y = (0 if math.isnan(v) else round(v) for v in vals[4:6])
    fields = {
        "frame": frame_m, "command": command, "autocontinue": int(auto),
        "param1": vals[0], "param2": vals[1], "param3": vals[2], "param4": vals[3],
        "x": x, "y": y, "z": vals[6],
    }
    return fields, jump_id


def _flatten(path: str, raw_items: list[Any]) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for i, raw in enumerate(raw_items):
        label = f"mission.items[{i}]"
        if isinstance(raw, dict) and raw.get("type") == "ComplexItem":
            kind = raw.get("complexItemType")
            if kind not in TRANSECT_TYPES:
                raise PlanFormatError(
                    path, f"ComplexItem {kind!r} not supported (only survey and CorridorScan are read)", label
                )
            transect = raw.get("TransectStyleComplexItem")
            inner = transect.get("Items") if isinstance(transect, dict) else None
            if not isinstance(inner, list) or not inner:
                raise PlanFormatError(path, f"{kind} has no saved TransectStyleComplexItem.Items", label)
            out.extend((f"{label}.Items[{k}]", it) for k, it in enumerate(inner))
        else:
            out.append((label, raw))
    return out


def _list(path: str, parent: dict[str, Any], key: str, where: str) -> list[Any]:
    v = parent.get(key)
    if v is None:
        return []
    if not isinstance(v, list):
        raise PlanFormatError(path, f"'{where}{key}' is not a list")
    return v


def _fence_items(path: str, fence: dict[str, Any]) -> list[MissionItem]:
    if not fence:
        return []
    if fence.get("version") != 2:
        if fence.get("polygons") or fence.get("circles"):
            raise PlanFormatError(path, f"geoFence version {fence.get('version')!r} not supported (2 expected)")
        return []
    items: list[MissionItem] = []

    def add(cmd: int, lat: Any, lon: Any, label: str, p1: float, z: float = 0.0) -> None:
        if not (_is_num(lat) and _is_num(lon)):
            raise PlanFormatError(path, "a fence point needs [lat, lon] numbers", label)
        check_latlon(path, label, float(lat), float(lon))
        try:
            items.append(
                MissionItem(
                    seq=len(items), frame=MavFrame.GLOBAL_INT, command=cmd, autocontinue=0, param1=p1,
                    x=deg_to_e7(lat), y=deg_to_e7(lon), z=z, mission_type=MissionType.FENCE,
                )
            )
        except ValueError as exc:
            raise PlanFormatError(path, str(exc).rstrip("."), label) from None

    for i, poly in enumerate(_list(path, fence, "polygons", "geoFence.")):
        label = f"geoFence.polygons[{i}]"
        pts = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(pts, list) or len(pts) < 3 or not isinstance(poly.get("inclusion"), bool):
            raise PlanFormatError(path, "a polygon needs 'inclusion' true/false and 3 or more [lat, lon]", label)
        inclusion = poly["inclusion"]
        cmd = MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        for p in pts:
            if not (isinstance(p, list) and len(p) >= 2):
                raise PlanFormatError(path, f"vertex {p!r} is not [lat, lon]", label)
            add(cmd, p[0], p[1], label, float(len(pts)))
    for i, circ in enumerate(_list(path, fence, "circles", "geoFence.")):
        label = f"geoFence.circles[{i}]"
        c = circ.get("circle") if isinstance(circ, dict) else None
        centre = c.get("center") if isinstance(c, dict) else None
        radius = c.get("radius") if isinstance(c, dict) else None
        if not (isinstance(centre, list) and len(centre) >= 2 and _is_num(radius) and float(radius) > 0):  # type: ignore[arg-type]
            raise PlanFormatError(path, "a circle needs 'center' [lat, lon] and a positive 'radius'", label)
        if not isinstance(circ.get("inclusion"), bool):
            raise PlanFormatError(path, "a circle needs 'inclusion' true/false", label)
        cmd = MavCmd.NAV_FENCE_CIRCLE_INCLUSION if circ["inclusion"] else MavCmd.NAV_FENCE_CIRCLE_EXCLUSION
        add(cmd, centre[0], centre[1], label, float(radius))  # type: ignore[arg-type]  # _is_num checked it
    ret = fence.get("breachReturn")
    if ret is not None:
        if not (isinstance(ret, list) and len(ret) == 3 and all(_is_num(v) for v in ret)):
            raise PlanFormatError(path, "breachReturn must be [lat, lon, alt]", "geoFence.breachReturn")
        add(MavCmd.NAV_FENCE_RETURN_POINT, ret[0], ret[1], "geoFence.breachReturn", 0.0, float(ret[2]))
    return items


def _rally_items(path: str, rally: dict[str, Any]) -> list[MissionItem]:
    if not rally:
        return []
    if rally.get("version") != 2:
        if rally.get("points"):
            raise PlanFormatError(path, f"rallyPoints version {rally.get('version')!r} not supported (2 expected)")
        return []
    items = []
    for i, p in enumerate(_list(path, rally, "points", "rallyPoints.")):
        label = f"rallyPoints.points[{i}]"
        if not (isinstance(p, list) and len(p) == 3 and all(_is_num(v) for v in p)):
            raise PlanFormatError(path, "a rally point must be [lat, lon, alt]", label)
        check_latlon(path, label, float(p[0]), float(p[1]))
        try:
            items.append(
                MissionItem(
                    seq=i, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_RALLY_POINT, autocontinue=0,
                    x=deg_to_e7(p[0]), y=deg_to_e7(p[1]), z=float(p[2]), mission_type=MissionType.RALLY,
                )
            )
        except ValueError as exc:
            raise PlanFormatError(path, str(exc).rstrip("."), label) from None
    return items


def loads(text: str, path: str = "<plan>") -> Mission:
    """Parse ``.plan`` text into a :class:`Mission` in the file's autopilot numbering.

    Raises:
        PlanFormatError: naming the file and the item at fault.
    """
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        # exc.msg may end in "starting at" (json's "Unterminated string starting at")
        msg = exc.msg.removesuffix(" at")
        raise PlanFormatError(path, f"not valid JSON ({msg} at line {exc.lineno}); truncated or corrupt?") from None
    except ValueError as exc:
        raise PlanFormatError(path, str(exc)) from None
    except RecursionError:
        raise PlanFormatError(path, "not a QGC plan (JSON nested too deeply)") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise PlanFormatError(path, "not a QGC plan (fileType 'Plan' expected)")
    if doc.get("version") != 1:
        raise PlanFormatError(path, f"plan version {doc.get('version')!r} not supported (1 expected)")
    mission_js = _obj(path, doc, "mission", "")
    if mission_js.get("version") != 2:
        raise PlanFormatError(path, f"mission version {mission_js.get('version')!r} not supported (2 expected)")
    fw = mission_js.get("firmwareType")
    if not isinstance(fw, int) or isinstance(fw, bool) or fw not in _AUTOPILOT_OF:
        raise PlanFormatError(path, f"firmwareType {fw!r} not supported (12 PX4, 3 ArduPilot, 0 generic)")
    autopilot = _AUTOPILOT_OF[fw]
    home = mission_js.get("plannedHomePosition")
    if not (isinstance(home, list) and len(home) == 3 and all(_is_num(v) for v in home)):
        raise PlanFormatError(path, "mission.plannedHomePosition must be [lat, lon, alt]")
    check_latlon(path, "mission.plannedHomePosition", float(home[0]), float(home[1]))
    if not (math.isfinite(home[2]) and abs(home[2]) <= MAX_ABS_ALT_M):
        raise PlanFormatError(path, f"home altitude {home[2]!r} not in ±{MAX_ABS_ALT_M:g} m",
                              "mission.plannedHomePosition")
    raw_items = mission_js.get("items")
    if not isinstance(raw_items, list):
        raise PlanFormatError(path, "mission.items missing or not a list")
    cruise = mission_js.get("cruiseSpeed", 5.0)
    if not (_is_num(cruise) and cruise > 0):
        cruise = 5.0  # QGC writes 0 or omits it for some vehicles; the items carry the real speed

    offset = 1 if autopilot == "ardupilot" else 0
    parsed: list[tuple[str, dict[str, Any]]] = []
    seq_of_jump_id: dict[int, int] = {}
    for label, raw in _flatten(path, raw_items):
        fields, jump_id = _simple_item(path, raw, label)
        seq = len(parsed) + offset
        if jump_id is not None:
            if jump_id in seq_of_jump_id:
                raise PlanFormatError(path, f"doJumpId {jump_id} used twice", label)
            seq_of_jump_id[jump_id] = seq
        parsed.append((label, fields))

    items: list[MissionItem] = [home_item(float(home[0]), float(home[1]), float(home[2]))] if offset else []
    for label, fields in parsed:
        if fields["command"] == MavCmd.DO_JUMP:
            target = fields["param1"]
            if not (math.isfinite(target) and target == int(target) and int(target) in seq_of_jump_id):
                raise PlanFormatError(path, f"DO_JUMP to doJumpId {target:g}, which no item has", label)
            fields["param1"] = float(seq_of_jump_id[int(target)])
        try:
            items.append(MissionItem(seq=len(items), **fields))
        except ValueError as exc:
            raise PlanFormatError(path, str(exc).rstrip("."), label) from None
    try:
        return Mission(
            items=tuple(items),
            fence=tuple(_fence_items(path, _obj(path, doc, "geoFence", "", required=False))),
            rally=tuple(_rally_items(path, _obj(path, doc, "rallyPoints", "", required=False))),
            home_lat_deg=float(home[0]),
            home_lon_deg=float(home[1]),
            home_alt_m=float(home[2]),
            autopilot=autopilot,  # type: ignore[arg-type]
            cruise_speed_m_s=float(cruise),
            name=PurePath(path).stem or "mission",
        )
    except ValueError as exc:
        raise PlanFormatError(path, str(exc).rstrip(".")) from None
