"""The item of a mission nearest to a vehicle in flight: where ``upload --start-at nearest`` flies on from.

Only NAV_WAYPOINT items are candidates (the loop's points: not the takeoff, a
landing, a return to launch or ArduPilot's home slot), measured horizontally by
great circle from the vehicle's GLOBAL_POSITION_INT.  Ties go to the earliest
item, so the same mission and position always give the same item.
"""

from __future__ import annotations

from dataclasses import dataclass

from mavsurv.errors import InputError
from mavsurv.mission.items import MavCmd, Mission
from mavsurv.mission.preflight import _distance_m


@dataclass(frozen=True, slots=True, kw_only=True)
class NearestItem:
    """The item to fly on from.

    Args:
        seq: its seq in the mission's own numbering (the vehicle's).
        distance_m: horizontal distance from the vehicle.
    """

    seq: int
    distance_m: float


def nearest_waypoint(mission: Mission, lat_deg: float, lon_deg: float) -> NearestItem:
    """The NAV_WAYPOINT of ``mission`` nearest to (``lat_deg``, ``lon_deg``).

    Raises:
        InputError: the mission has no NAV_WAYPOINT to fly on from.
    """
    best: NearestItem | None = None
    for it in mission.items:
        if it.command != MavCmd.NAV_WAYPOINT or not it.has_position:
            continue
        if mission.autopilot == "ardupilot" and it.seq == 0:
            continue  # the home slot
        d = _distance_m((lat_deg, lon_deg), (it.lat_deg, it.lon_deg))
        if best is None or d < best.distance_m:
            best = NearestItem(seq=it.seq, distance_m=d)
    if best is None:
        raise InputError("--start-at nearest: the mission has no waypoint (NAV_WAYPOINT) to fly on from")
    return best
