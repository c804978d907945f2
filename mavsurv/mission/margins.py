"""No-fly margins: keep every flown segment ``no_fly_margin_m`` outside every no-fly cell.

Geometry (derived in ``docs/safety.md``).  Work in the grid's own frame in metres
(x along the columns, y along the rows; the grid's rotation is a rigid motion, so
distances are those on the ground).  The *keep-out* set is every no-fly cell
grown by the margin with square corners (the exclusion fence), plus everything
outside the grid's cell area (the inclusion fence is that area grown by the
margin, so staying inside the cells keeps the margin to it as well).

* A leg between two waypoints is the straight segment between them.
* A vehicle may switch to the next waypoint Q anywhere inside the acceptance
  circle D(P, R) of waypoint P and then fly straight to Q.  The union of those
  segments is the convex hull of the disc and Q, which is also the union of the
  discs D(P + t (Q - P), R (1 - t)) for t in [0, 1].  So the hull keeps clear of
  a convex keep-out box B exactly when ``dist(C(t), B) >= R (1 - t)`` for every
  t, i.e. when ``R <= min_t dist(C(t), B) / (1 - t)``.
* ``dist(C(t), B)`` is convex in t and ``1 - t`` is affine and positive, so the
  ratio is quasi-convex: its minimum on [0, 1) is found by a bounded scalar
  search (SciPy's Brent), which cannot stop in a false local minimum.

:func:`cap_acceptance` applies this to every NAV_WAYPOINT of a built mission and
every item that may fly next (the next position item, DO_JUMP targets, home for
RTL); :func:`check_legs` refuses a leg that would itself break the margin.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

from mavsurv.errors import InputError
from mavsurv.mission.items import MavCmd, MissionItem
from mavsurv.mission.site_fence import check_shape_leg
from mavsurv.survey.grid import Cell
from mavsurv.survey.survey_map import SurveyMap

Box = tuple[float, float, float, float]
"""An axis-aligned box (x0, y0, x1, y1) in metres in the grid frame."""
Point = tuple[float, float]

#: Radii are written rounded down to this step (m); the wire carries float32.
RADIUS_STEP_M = 0.01
#: Slack kept for degE7 rounding of waypoint positions (1.1 cm at most) and float32 radii.
_SLACK_M = 0.02


def to_grid_m(survey_map: SurveyMap, lat_deg: float, lon_deg: float) -> Point:
    """(lat, lon) -> (x, y) metres in the grid frame (x = col * cell size, y = row * cell size)."""
    r, c = survey_map.grid.latlon_to_grid(lat_deg, lon_deg)
    s = survey_map.grid.cell_size_m
    return (c * s, r * s)


def keep_out_boxes(survey_map: SurveyMap, margin_m: float) -> list[Box]:
    """Every no-fly cell grown by ``margin_m`` (square corners), in grid metres."""
    s = survey_map.grid.cell_size_m
    half = s / 2 + margin_m
    return [(c * s - half, r * s - half, c * s + half, r * s + half) for r, c in sorted(survey_map.no_fly)]


def grid_area(survey_map: SurveyMap) -> Box:
    """The grid's cell area (outer cell edges) in grid metres."""
    g = survey_map.grid
    s = g.cell_size_m
    return (-s / 2, -s / 2, (g.cols - 0.5) * s, (g.rows - 0.5) * s)


def point_box_distance(p: Point, box: Box) -> float:
    """Euclidean distance from a point to a box (0 inside)."""
    dx = max(box[0] - p[0], 0.0, p[0] - box[2])
    dy = max(box[1] - p[1], 0.0, p[1] - box[3])
    return math.hypot(dx, dy)


def depth_inside(p: Point, box: Box) -> float:
    """Distance from a point inside ``box`` to its edge (negative outside)."""
    return min(p[0] - box[0], box[2] - p[0], p[1] - box[1], box[3] - p[1])


def segment_box_distance(p: Point, q: Point, box: Box) -> float:
    """Smallest distance from the segment p-q to a box (0 if they meet)."""
    from shapely.geometry import LineString
    from shapely.geometry import Point as SPoint
    from shapely.geometry import box as sbox

    geom = SPoint(p) if p == q else LineString([p, q])
    return float(geom.distance(sbox(*box)))


def cone_radius_limit(p: Point, q: Point, box: Box) -> float:
    """Largest R with hull(D(p, R), q) clear of ``box`` (inf if no R touches it; 0 if p-q meets it)."""
    if segment_box_distance(p, q, box) <= 0.0:
        return 0.0
    if p == q:
        return point_box_distance(p, box)

    from scipy.optimize import minimize_scalar

    def ratio(t: float) -> float:
        c = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
        return point_box_distance(c, box) / (1.0 - t)

    res = minimize_scalar(ratio, bounds=(0.0, 1.0 - 1e-9), method="bounded", options={"xatol": 1e-10})
    return float(min(res.fun, ratio(0.0)))


def _near(p: Point, q: Point, box: Box, reach_m: float) -> bool:
    """Whether ``box`` comes within ``reach_m`` of the bounding box of p-q (a cheap pre-filter)."""
    return not (box[0] > max(p[0], q[0]) + reach_m or box[2] < min(p[0], q[0]) - reach_m
                or box[1] > max(p[1], q[1]) + reach_m or box[3] < min(p[1], q[1]) - reach_m)


def area_radius_limit(p: Point, q: Point, area: Box) -> float:
    """Largest R with hull(D(p, R), q) inside ``area`` (the area is convex and holds q: the disc decides)."""
    del q
    return depth_inside(p, area)


@dataclass(frozen=True, slots=True)
class Capped:
    """One waypoint whose acceptance radius was lowered."""

    seq: int
    cell: Cell
    asked_m: float
    capped_m: float


def successors(items: Sequence[MissionItem], seq: int) -> Iterator[int]:
    """Seqs of the position items (or RTL items) that may be flown right after item ``seq``.

    Follows DO_JUMP both ways (jump and fall through once the repeats are used),
    skips other DO/CONDITION items; NAV_RETURN_TO_LAUNCH is yielded itself (it flies home).
    """
    seen: set[int] = set()
    todo = [seq + 1]
    while todo:
        i = todo.pop()
        if i in seen or not 0 <= i < len(items):
            continue
        seen.add(i)
        it = items[i]
        if it.command == MavCmd.NAV_RETURN_TO_LAUNCH:
            yield i
        elif it.command == MavCmd.DO_JUMP:
            todo.append(i + 1)
            if math.isfinite(it.param1) and it.param2 != 0:
                todo.append(int(it.param1))
        elif it.has_position and (it.x, it.y) != (0, 0):
            yield i
        else:
            todo.append(i + 1)


def _position(survey_map: SurveyMap, it: MissionItem, home: Point) -> Point:
    if it.command == MavCmd.NAV_RETURN_TO_LAUNCH:
        return home
    return to_grid_m(survey_map, it.lat_deg, it.lon_deg)


def _cell_of(survey_map: SurveyMap, it: MissionItem) -> Cell:
    r, c = survey_map.grid.latlon_to_grid(it.lat_deg, it.lon_deg)
    return (round(r), round(c))


def _flown(items: Sequence[MissionItem], first: int) -> list[int]:
    return [i for i, it in enumerate(items) if i >= first and it.has_position and (it.x, it.y) != (0, 0)]


def check_legs(survey_map: SurveyMap, items: Sequence[MissionItem], margin_m: float, home: Point,
               first: int = 0) -> None:
    """Refuse a mission whose straight legs come closer than ``margin_m`` to a no-fly cell or leave the grid.

    Args:
        survey_map: the map (no-fly cells, grid).
        items: mission items (PX4 numbering when ``first`` is 0).
        margin_m: the margin.
        home: home in grid metres (where RTL flies).
        first: the first item flown (1 skips ArduPilot's home slot).

    Raises:
        InputError: naming the leg and the cell.
    """
    boxes = keep_out_boxes(survey_map, margin_m)
    cells = sorted(survey_map.no_fly)
    area = grid_area(survey_map)
    for i in _flown(items, first):
        p = _position(survey_map, items[i], home)
        for j in successors(items, i):
            q = _position(survey_map, items[j], home)
            what = "the return to launch" if items[j].command == MavCmd.NAV_RETURN_TO_LAUNCH else f"item {j}"
            for cell, box in zip(cells, boxes, strict=True):
                if _near(p, q, box, 0.0) and segment_box_distance(p, q, box) <= 0.0:
                    raise InputError(
                        f"the straight leg from item {i} to {what} passes within the {margin_m:g} m "
                        f"no-fly margin of cell {list(cell)}"
                    )
            if min(depth_inside(p, area), depth_inside(q, area)) < 0:
                raise InputError(f"the leg from item {i} to {what} leaves the grid")
            if survey_map.shapes is not None:  # a built site: the real area and zones too (docs/sites.md)
                check_shape_leg(survey_map, p, q, margin_m, f"the straight leg from item {i} to {what}")


def cap_acceptance(survey_map: SurveyMap, items: Sequence[MissionItem], margin_m: float, home: Point,
                   first: int = 0) -> tuple[tuple[MissionItem, ...], list[Capped]]:
    """Lower each NAV_WAYPOINT's acceptance radius (param2) so that corner cutting keeps the margin.

    For waypoint P and every item Q that may be flown next, the acceptance radius
    R must keep hull(D(P, R), Q) outside every grown no-fly cell and inside the
    grid (see the module docstring).  Radii that already do are left alone.

    Returns:
        The items (same seqs) and the waypoints that were capped.
    """
    boxes = keep_out_boxes(survey_map, margin_m)
    area = grid_area(survey_map)
    out = list(items)
    capped: list[Capped] = []
    for i in _flown(items, first):
        it = items[i]
        if it.command != MavCmd.NAV_WAYPOINT or not (math.isfinite(it.param2) and it.param2 > 0):
            continue
        p = _position(survey_map, it, home)
        limit = math.inf
        for j in list(successors(items, i)) or [i]:
            q = _position(survey_map, items[j], home)
            # A box farther than the asked radius from the leg cannot lower it (the ratio is at least
            # the distance to the leg): only nearby boxes are searched.
            near = [b for b in boxes if _near(p, q, b, it.param2)]
            limit = min(limit, area_radius_limit(p, q, area), *(cone_radius_limit(p, q, b) for b in near))
        limit -= _SLACK_M
        if it.param2 > limit:
            radius = max(math.floor(limit / RADIUS_STEP_M) * RADIUS_STEP_M, RADIUS_STEP_M)
            out[i] = replace(it, param2=round(radius, 6))
            capped.append(Capped(seq=it.seq, cell=_cell_of(survey_map, it), asked_m=it.param2, capped_m=radius))
    return tuple(out), capped


def cap_note(capped: Sequence[Capped], margin_m: float) -> str:
    """One line saying which acceptance radii were capped ('' if none)."""
    if not capped:
        return ""
    low = min(capped, key=lambda c: c.capped_m)
    asked = max(c.asked_m for c in capped)
    n = len(capped)
    return (
        f"acceptance radius capped at {n} waypoint{'s' if n != 1 else ''} (from {asked:g} m, down to "
        f"{low.capped_m:g} m at item {low.seq}, cell {list(low.cell)}) so that corner cutting keeps the "
        f"{margin_m:g} m no-fly margin"
    )
