"""What a plan view draws: map, no-fly shapes, targets, legs, mission items and fence, in lat/lon.

A :class:`Scene` is a flat list of :class:`Shape` records, each with the ``kind``
of the page's test contract (``docs/view.md``): ``area``, ``grid``, ``no-fly``,
``target``, ``leg``, ``item``, ``fence``.  Geometry stays in (lat_deg, lon_deg);
:mod:`mavsurv.view.html` projects it.  Nothing here draws or writes files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from mavsurv.errors import InputError
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.fence import corner_latlon, no_fly_regions, region_outlines
from mavsurv.mission.formats._common import command_name
from mavsurv.mission.formats._geo import fence_shapes
from mavsurv.mission.items import Mission, MissionItem
from mavsurv.planning.route import Route
from mavsurv.survey.survey_map import SurveyMap

LatLon = tuple[float, float]
KINDS = ("area", "grid", "no-fly", "target", "leg", "item", "fence", "base")
MAP_SUFFIXES = (".yaml", ".yml")


@dataclass(frozen=True, slots=True, kw_only=True)
class Shape:
    """One drawn element.

    Args:
        kind: one of :data:`KINDS`.
        geometry: "polygon", "polyline", "point", "circle", or "listed" (a mission item with no
            position, listed beside the map).
        points: vertices (lat_deg, lon_deg); a circle has its centre only; "listed" has none.
        name: the element's name (a target's, an item's ``#seq COMMAND``), or None.
        radius_m: a circle's radius.
        info: fields shown on hover (targets) or click (items), as text.
        colour: the stroke colour (``#rrggbb``) when it is not the kind's (a fleet slot's legs), or None.
        data: more ``data-*`` attributes of the element (e.g. ``{"data-slot": "2"}``).
    """

    kind: str
    geometry: str
    points: tuple[LatLon, ...]
    name: str | None = None
    radius_m: float = 0.0
    info: dict[str, str] = field(default_factory=dict)
    colour: str | None = None
    data: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind={self.kind!r} not understood.")
        if self.geometry not in ("polygon", "polyline", "point", "circle", "listed"):
            raise ValueError(f"geometry={self.geometry!r} not understood.")
        finite = all(math.isfinite(a) and math.isfinite(b) for a, b in self.points)
        if (not self.points) != (self.geometry == "listed") or not finite:
            raise ValueError(f"{self.kind} {self.name!r}: points must be finite, and empty only when listed.")
        if self.radius_m < 0 or not math.isfinite(self.radius_m):
            raise ValueError(f"radius_m={self.radius_m} not understood.")
        if self.colour is not None and not _is_hex_colour(self.colour):
            raise ValueError(f"colour={self.colour!r} not understood (#rrggbb).")
        if not all(k.startswith("data-") and k[5:].replace("-", "").isalnum() for k in self.data):
            raise ValueError(f"data={self.data!r}: keys must be data-* attribute names.")


def _is_hex_colour(text: str) -> bool:
    return len(text) == 7 and text[0] == "#" and all(c in "0123456789abcdefABCDEF" for c in text[1:])


@dataclass(frozen=True, slots=True, kw_only=True)
class Scene:
    """Everything one view draws, and a title."""

    title: str
    shapes: tuple[Shape, ...]
    schedule: tuple[dict[str, str], ...] = ()
    """A fleet's sorties, one row each (listed beside the map; keys are the columns)."""

    def of_kind(self, kind: str) -> list[Shape]:
        """The shapes of one kind, in drawing order."""
        return [s for s in self.shapes if s.kind == kind]

    def bounds(self) -> tuple[float, float, float, float]:
        """(south, west, north, east) of every point drawn."""
        lats = [p[0] for s in self.shapes for p in s.points]
        lons = [p[1] for s in self.shapes for p in s.points]
        return min(lats), min(lons), max(lats), max(lons)


def _num(v: float) -> str:
    return "NaN" if math.isnan(v) else f"{v:g}"


def map_shapes(m: SurveyMap, lags_s: dict[str, float] | None = None,
               passes: dict[str, int] | None = None) -> list[Shape]:
    """The map: its area, grid lines, no-fly regions (traced outlines) and targets with weights.

    ``lags_s`` and ``passes``: a loop plan's planned time lag and passes per loop, by target name.
    """
    g = m.grid
    out = [Shape(kind="area", geometry="polygon", points=tuple(g.corners_latlon()), name=m.name,
                 info={"cells": f"{g.rows} x {g.cols} of {g.cell_size_m:g} m"})]
    for r in range(1, g.rows):
        out.append(Shape(kind="grid", geometry="polyline",
                         points=(g.grid_to_latlon(r - 0.5, -0.5), g.grid_to_latlon(r - 0.5, g.cols - 0.5))))
    for c in range(1, g.cols):
        out.append(Shape(kind="grid", geometry="polyline",
                         points=(g.grid_to_latlon(-0.5, c - 0.5), g.grid_to_latlon(g.rows - 0.5, c - 0.5))))
    for i, region in enumerate(no_fly_regions(m.no_fly)):
        for loop in region_outlines(region):
            out.append(Shape(kind="no-fly", geometry="polygon", name=f"no-fly {i + 1}",
                             points=tuple(corner_latlon(g, c) for c in loop),
                             info={"cells": str(len(region)), "margin": f"{m.no_fly_margin_m:g} m"}))
    for t in m.targets:
        info = {"cell": f"[{t.cell[0]},{t.cell[1]}]", "weight": f"{t.weight:g}"}
        if lags_s is not None:
            lag = lags_s.get(t.name)
            info["planned time lag"] = f"{lag:.1f} s" if lag is not None else "not passed"
        if passes is not None and t.name in passes:
            info["passes per loop"] = str(passes[t.name])
        out.append(Shape(kind="target", geometry="point", name=t.name, points=(g.cell_to_latlon(t.cell),),
                         info=info))
    return out


def route_legs(route: Route) -> list[Shape]:
    """One leg per move of the route, numbered in flying order; loop legs say so."""
    g = route.survey_map.grid
    span = route.loop_span
    out = []
    for i, (a, b) in enumerate(zip(route.cells, route.cells[1:], strict=False)):
        part = "loop" if span is not None and span[0] <= i < span[1] else "transit"
        out.append(Shape(kind="leg", geometry="polyline", name=f"leg {i + 1}",
                         points=(g.cell_to_latlon(a), g.cell_to_latlon(b)),
                         info={"from": f"[{a[0]},{a[1]}]", "to": f"[{b[0]},{b[1]}]", "part": part}))
    return out


def _item_info(it: MissionItem) -> dict[str, str]:
    info = {"seq": str(it.seq), "command": f"{command_name(it.command)} ({it.command})", "frame": str(it.frame)}
    for k in ("param1", "param2", "param3", "param4"):
        info[k] = _num(getattr(it, k))
    if it.has_position:
        info["lat"], info["lon"] = f"{it.lat_deg:.7f}", f"{it.lon_deg:.7f}"
    info["alt"] = _num(it.z)
    return info


def mission_shapes(mission: Mission, *, legs: bool) -> list[Shape]:
    """The mission's positional items (numbered), the legs between them if ``legs``, and the fence."""
    out: list[Shape] = []
    placed = [it for it in mission.items if it.has_position and (it.x or it.y)]
    placed_seqs = {it.seq for it in placed}
    if legs:
        for i, (a, b) in enumerate(zip(placed, placed[1:], strict=False)):
            out.append(Shape(kind="leg", geometry="polyline", name=f"leg {i + 1}",
                             points=((a.lat_deg, a.lon_deg), (b.lat_deg, b.lon_deg)),
                             info={"from": f"item {a.seq}", "to": f"item {b.seq}"}))
    for it in mission.items:
        if it.seq in placed_seqs:
            out.append(Shape(kind="item", geometry="point", name=f"#{it.seq} {command_name(it.command)}",
                             points=((it.lat_deg, it.lon_deg),), info=_item_info(it)))
        else:  # listed beside the map, at no position
            out.append(Shape(kind="item", geometry="listed", name=f"#{it.seq} {command_name(it.command)}",
                             points=(), info=_item_info(it)))
    for n, (shape, inclusion, group) in enumerate(fence_shapes(mission)):
        what = "inclusion" if inclusion else "exclusion"
        if shape == "polygon":
            out.append(Shape(kind="fence", geometry="polygon", name=f"fence {n + 1} {what}",
                             points=tuple((it.lat_deg, it.lon_deg) for it in group), info={"type": what}))
        elif shape == "circle":
            it = group[0]
            out.append(Shape(kind="fence", geometry="circle", name=f"fence {n + 1} {what}",
                             points=((it.lat_deg, it.lon_deg),), radius_m=float(it.param1),
                             info={"type": what, "radius": f"{it.param1:g} m"}))
    return out


def scene_from_map(m: SurveyMap) -> Scene:
    """A map alone: area, grid, no-fly shapes and targets (no plan, so no time lags)."""
    return Scene(title=m.name, shapes=tuple(map_shapes(m)))


def scene_from_route(route: Route, options: MissionOptions | None = None, mission: Mission | None = None) -> Scene:
    """A planned route: the map, the route's legs, and the mission it becomes (items and fence).

    ``mission``: that mission when the caller built it already (else built with ``options``).
    """
    extra = route.extra or {}
    lags = extra.get("time_lags_s")
    lags_s = {str(k): float(v) for k, v in lags.items()} if isinstance(lags, dict) else None
    raw_passes = extra.get("passes")
    passes = {str(k): int(v) for k, v in raw_passes.items()} if isinstance(raw_passes, dict) else None
    if mission is None:
        mission = build_mission(route, options or MissionOptions())
    shapes = map_shapes(route.survey_map, lags_s, passes) + route_legs(route) + mission_shapes(mission, legs=False)
    return Scene(title=f"{route.survey_map.name} ({route.method})", shapes=tuple(shapes))


def scene_from_mission(mission: Mission, title: str) -> Scene:
    """A mission file: its items, the legs between them, its fence."""
    shapes = mission_shapes(mission, legs=True)
    if not any(s.points for s in shapes):
        raise InputError(f"{title}: the mission has no item with a position to draw")
    return Scene(title=title, shapes=tuple(shapes))


def scene_json(scene: Scene) -> dict[str, Any]:
    """The scene as plain data (for tests and for the page's script)."""
    return {"title": scene.title, "shapes": [
        {"kind": s.kind, "geometry": s.geometry, "name": s.name, "points": [list(p) for p in s.points],
         "radius_m": s.radius_m, "info": s.info} for s in scene.shapes]}
