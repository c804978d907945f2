"""The emulated geofence: the uploaded fence, the parameters that arm it, and what a breach does.

Pass rule (PX4 PR #7238, facts file §1.9): the vehicle is inside when it is in
at least one inclusion shape (if there are any) and in no exclusion shape;
polygons are tested in the local ENU plane around home, circles by distance.

Enabling and actions, per flavour:

* ArduPilot: ``FENCE_ENABLE`` (0 off, default; 1 on) and ``FENCE_ACTION``
  (0 report only, 1 RTL or land (default), 2 land, 3 SmartRTL or RTL, 4 brake
  or land, 5 SmartRTL or land; ArduPilot ``libraries/AC_Fence/AC_Fence.cpp``
  parameter table).  DO_FENCE_ENABLE (207) in a mission sets FENCE_ENABLE from p1.
* PX4: ``GF_ACTION`` (0 none, 1 warning (default), 2 hold (AUTO.LOITER), 3 return
  (AUTO.RTL), 4 terminate, 5 land; PX4 ``msg/GeofenceResult.msg`` and
  ``src/modules/navigator/geofence_params.c``); any action but 0 checks the fence.

A breach is noticed when the vehicle, armed and in the air, goes from inside to
outside: a critical STATUSTEXT ("Geofence breached: ...") and the action's mode
change.  Being outside again only counts after it came back inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mavsurv.emulator.dynamics import Geo
from mavsurv.emulator.modes import Behaviour
from mavsurv.mission.items import MavCmd, MissionItem

#: STATUSTEXT severity MAV_SEVERITY_CRITICAL.
CRITICAL = 2
#: Parameter names, defaults and allowed values per flavour.
FENCE_PARAMS: dict[str, dict[str, tuple[float, tuple[int, ...]]]] = {
    "ardupilot": {"FENCE_ENABLE": (0.0, (0, 1)), "FENCE_ACTION": (1.0, (0, 1, 2, 3, 4, 5))},
    "px4": {"GF_ACTION": (1.0, (0, 1, 2, 3, 4, 5))},
}
#: What each action value does (None = report only).  ArduPilot's SmartRTL and brake are
#: emulated as RTL and hold; PX4's terminate as land (the emulator does not drop vehicles).
_ACTIONS: dict[str, dict[int, Behaviour | None]] = {
    "ardupilot": {0: None, 1: Behaviour.RTL, 2: Behaviour.LAND, 3: Behaviour.RTL, 4: Behaviour.HOLD,
                  5: Behaviour.RTL},
    "px4": {0: None, 1: None, 2: Behaviour.HOLD, 3: Behaviour.RTL, 4: Behaviour.LAND, 5: Behaviour.LAND},
}

Shape = tuple[str, bool, list[tuple[float, float]], float]
"""(kind "polygon" or "circle", inclusion, ENU vertices or [centre], radius m)."""


def _shapes(items: tuple[MissionItem, ...]) -> list[tuple[int, list[MissionItem]]]:
    """Group fence items: a polygon is ``param1`` consecutive vertices of one command, a circle one item."""
    out: list[tuple[int, list[MissionItem]]] = []
    k = 0
    while k < len(items):
        it = items[k]
        polygon = it.command in (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
        n = max(1, int(it.param1)) if polygon and math.isfinite(it.param1) else 1
        out.append((it.command, list(items[k:k + n])))
        k += n
    return out


def _in_polygon(e: float, n: float, pts: list[tuple[float, float]]) -> bool:
    inside = False
    for (e1, n1), (e2, n2) in zip(pts, pts[1:] + pts[:1], strict=True):
        if (n1 > n) != (n2 > n) and e < e1 + (n - n1) * (e2 - e1) / (n2 - n1):
            inside = not inside
    return inside


@dataclass(slots=True)
class Geofence:
    """Fence shapes and parameters of one emulated vehicle."""

    flavour: str
    params: dict[str, float] = field(default_factory=dict)
    shapes: list[Shape] = field(default_factory=list)
    was_inside: bool = True
    breaches: int = 0

    def __post_init__(self) -> None:
        if not self.params:
            self.params = {name: spec[0] for name, spec in FENCE_PARAMS[self.flavour].items()}

    def set_items(self, items: tuple[MissionItem, ...], geo: Geo) -> None:
        """Store an uploaded fence (mission_type 1 items) as shapes in ENU metres."""
        shapes: list[Shape] = []
        for cmd, group in _shapes(items):
            pts = [geo.to_enu(g.lat_deg, g.lon_deg) for g in group]
            if cmd in (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
                shapes.append(("polygon", cmd == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, pts, 0.0))
            elif cmd in (MavCmd.NAV_FENCE_CIRCLE_INCLUSION, MavCmd.NAV_FENCE_CIRCLE_EXCLUSION):
                shapes.append(("circle", cmd == MavCmd.NAV_FENCE_CIRCLE_INCLUSION, pts[:1], group[0].param1))
        self.shapes = shapes
        self.was_inside = True

    def set_param(self, name: str, value: float) -> bool:
        """Set a fence parameter; False for an unknown name or a value it does not take."""
        spec = FENCE_PARAMS[self.flavour].get(name)
        if spec is None or not math.isfinite(value) or value != int(value) or int(value) not in spec[1]:
            return False
        self.params[name] = float(value)
        return True

    @property
    def enabled(self) -> bool:
        """Whether breaches are checked at all."""
        if self.flavour == "ardupilot":
            return self.params["FENCE_ENABLE"] == 1
        return self.params["GF_ACTION"] != 0

    @property
    def action(self) -> Behaviour | None:
        """What a breach does (None: report only)."""
        key = "FENCE_ACTION" if self.flavour == "ardupilot" else "GF_ACTION"
        return _ACTIONS[self.flavour][int(self.params[key])]

    def inside(self, e: float, n: float) -> bool:
        """The pass rule at (e, n)."""
        inclusions = [s for s in self.shapes if s[1]]
        if inclusions and not any(self._in(s, e, n) for s in inclusions):
            return False
        return not any(self._in(s, e, n) for s in self.shapes if not s[1])

    @staticmethod
    def _in(shape: Shape, e: float, n: float) -> bool:
        kind, _incl, pts, radius = shape
        if kind == "circle":
            return math.hypot(e - pts[0][0], n - pts[0][1]) <= radius
        return _in_polygon(e, n, pts)

    def check(self, e: float, n: float, flying: bool) -> str | None:
        """Called every step: the breach message when the vehicle has just left the fenced area, else None."""
        if not (self.shapes and self.enabled and flying):
            self.was_inside = True
            return None
        now_inside = self.inside(e, n)
        breached = self.was_inside and not now_inside
        self.was_inside = now_inside
        if not breached:
            return None
        self.breaches += 1
        act = self.action
        what = {None: "report only", Behaviour.RTL: "returning", Behaviour.HOLD: "holding",
                Behaviour.LAND: "landing"}[act]
        return f"Geofence breached: {what}"
