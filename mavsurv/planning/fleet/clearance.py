"""Take-off clearance: the one rule the fleet flight holds a take-off by and the planner times sorties with.

Every vehicle climbs vertically over its own pad (:mod:`.pads`) to its own layer, through the
layers of the vehicles below it.  :func:`takeoff_clear` says whether vehicle ``v`` may start
climbing to ``climb_m`` now.  Another vehicle holds it while it is

* **active** (starting, airborne or landing; not parked),
* lower than ``climb_m + layer_m`` (within a layer of some height ``v`` climbs through), and
* **on a route that comes near the pad soon**: the part of its route ahead that it flies at
  cruise speed within :func:`climb_window_s` (the climb at :data:`CLIMB_M_S` plus
  :data:`CLEAR_MARGIN_S`), from where it is now, passes within :data:`CLEAR_RADIUS_M`
  (:data:`HORIZONTAL_SEPARATION_M` plus a margin for corner cutting and telemetry age) of the
  pad (:func:`closest_ahead_m`).

It is also held while another active vehicle is over its own pad or gets there within the same
reach (climbing or descending there: :data:`AT_PAD_M`) and the climber's own route ahead passes
within :data:`CLEAR_RADIUS_M` of that pad: the climber would fly past a vertical move.  A landing
itself cannot be held, so :mod:`.pads` keeps the pads away from every loop.  Pads are
:data:`~.pads.PAD_SPACING_M` apart, so two vertical moves never meet.  (With one shared base cell
they did: the old rule counted only the vehicles *below* the climber, so a higher vehicle
returning to the base began its descent onto a vehicle climbing there, the 0 m event of
docs/performance.md, "Fleet flight".)

The route ahead is the same in both callers: the flight (``ScheduleRunner._base_clear`` in
:mod:`mavsurv.flight.fleet_schedule`, emulated and real fleets) takes a vehicle's position from its
telemetry and its route from its mission's waypoints from the one it flies to (MISSION_CURRENT); the planner
(:func:`mavsurv.planning.fleet.tracks.clear_takeoffs`) takes both from the schedule's planned
tracks.  Holds are not counted (the route is walked at cruise speed), so both over-reach alike.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from mavsurv.survey.fleet_spec import CLIMB_M_S, HORIZONTAL_SEPARATION_M

CLEAR_MARGIN_S = 2.0
"""Seconds added to the climb in :func:`climb_window_s` (start latency, telemetry age)."""
CLEAR_RADIUS_M = HORIZONTAL_SEPARATION_M + 5.0
"""A route ahead this near the pad holds the climb: the separation plus 5 m (an autopilot cuts a
corner inside its acceptance radius, and positions are sampled)."""
AT_PAD_M = HORIZONTAL_SEPARATION_M / 2.0
"""A vehicle this near its own pad is climbing or descending there."""
CHECK_WINDOW_S = 5.0
"""The planner keeps a planned take-off clear this long either side (the flight's start lead and lag)."""

XY = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Neighbour:
    """What the rule needs of another vehicle at one instant.

    Attributes:
        closest_ahead_m: :func:`closest_ahead_m` of its route ahead from the climber's pad.
        rel_alt_m: its height above its home (pads share the base's altitude).
        active: starting, airborne or landing (not parked on its pad).
        own_pad_ahead_m: :func:`closest_ahead_m` of its route ahead from its own pad.
        pad_from_route_m: the same of the climber's route ahead from the other's pad.
    """

    closest_ahead_m: float
    rel_alt_m: float
    active: bool
    own_pad_ahead_m: float = math.inf
    pad_from_route_m: float = math.inf


def climb_window_s(climb_m: float) -> float:
    """How far ahead (s) the rule looks for a climb to ``climb_m``."""
    return climb_m / CLIMB_M_S + CLEAR_MARGIN_S


def _point_segment_m(p: XY, a: XY, b: XY) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    n2 = dx * dx + dy * dy
    u = 0.0 if n2 <= 0.0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / n2))
    return math.hypot(a[0] + u * dx - p[0], a[1] + u * dy - p[1])


def closest_ahead_m(pad: XY, here: XY, ahead: Sequence[XY], reach_m: float) -> float:
    """The least distance from ``pad`` of the polyline ``here``, ``ahead[0]``, ... over its first ``reach_m`` metres.

    Points are planar metres (any origin, one for all).
    """
    best = math.hypot(here[0] - pad[0], here[1] - pad[1])
    left = reach_m
    a = here
    for nxt in ahead:
        if left <= 0.0:
            break
        seg = math.hypot(nxt[0] - a[0], nxt[1] - a[1])
        b = nxt
        if seg > left:  # only the first `left` metres of this leg
            b = (a[0] + (nxt[0] - a[0]) * left / seg, a[1] + (nxt[1] - a[1]) * left / seg)
            seg = left
        best = min(best, _point_segment_m(pad, a, b))
        left -= seg
        a = b
    return best


def blocking(climb_m: float, layer_m: float, other: Neighbour) -> bool:
    """Whether ``other`` holds a climb to ``climb_m`` (module text)."""
    if not other.active:
        return False
    if other.rel_alt_m < climb_m + layer_m and other.closest_ahead_m < CLEAR_RADIUS_M:
        return True
    return other.own_pad_ahead_m < AT_PAD_M and other.pad_from_route_m < CLEAR_RADIUS_M


def takeoff_clear(climb_m: float, layer_m: float, others: Iterable[Neighbour]) -> bool:
    """Whether a vehicle may start its climb to ``climb_m`` over its pad now (module text)."""
    return not any(blocking(climb_m, layer_m, o) for o in others)
