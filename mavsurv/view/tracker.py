"""What the live page shows, kept from the telemetry: each vehicle's state and track, each target's wait.

Pure: fed :class:`~mavsurv.link.monitor.Telemetry`-like records with their own
times, asked for a :meth:`Tracker.snapshot` at a given time; no clock, no I/O.

A target is *passed* when a vehicle comes within ``pass_radius_m`` of it
horizontally, the rule of :func:`mavsurv.flight.timelag.target_visits` (there the
mission's acceptance radius).  Its *wait* is the time since it was last passed, or
since the watch began if it has not been passed yet; against its planned time
lag, the bar is ``ok`` below 80 %, ``amber`` from 80 %, ``red`` when overdue.
A vehicle whose last HEARTBEAT is older than ``lost_after_s`` is ``lost``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Protocol

from mavsurv.survey.grid import horizontal_distance_m

AMBER_FRACTION = 0.8


class TelemetryLike(Protocol):
    """The fields of :class:`mavsurv.link.monitor.Telemetry` read here."""

    sysid: int
    time_s: float
    heartbeat: bool
    mode: str | None
    armed: bool | None
    autopilot: str | None
    lat_deg: float | None
    lon_deg: float | None
    rel_alt_m: float | None
    heading_deg: float | None
    current_seq: int | None
    battery_pct: int | None
    gps_fix: str | None
    satellites: int | None


@dataclass(frozen=True, slots=True, kw_only=True)
class WatchedTarget:
    """A target the page keeps a bar for."""

    name: str
    lat_deg: float
    lon_deg: float
    planned_lag_s: float | None = None
    weight: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and math.isfinite(self.lon_deg)):
            raise ValueError(f"target {self.name!r}: position not understood.")
        if self.planned_lag_s is not None and not (math.isfinite(self.planned_lag_s) and self.planned_lag_s > 0):
            raise ValueError(f"target {self.name!r}: planned_lag_s={self.planned_lag_s} not understood.")


_FIELDS = ("mode", "armed", "autopilot", "lat_deg", "lon_deg", "rel_alt_m", "heading_deg", "current_seq",
           "battery_pct", "gps_fix", "satellites")


@dataclass
class _Vehicle:
    sysid: int
    last_heartbeat_s: float | None = None
    state: dict[str, Any] = field(default_factory=dict)
    trail: deque[tuple[float, float]] = field(default_factory=deque)


class Tracker:
    """Vehicles and target waits from telemetry.

    Args:
        targets: the targets to keep bars for.
        start_s: when the watch began (a target's wait counts from here until its first pass).
        pass_radius_m: a target is passed within this horizontal distance.
        lost_after_s: a vehicle is lost after this long without a HEARTBEAT.
        trail_points: positions kept per vehicle for its trail.
        trail_step_m: a position is added to the trail once this far from the last one.
    """

    def __init__(self, targets: tuple[WatchedTarget, ...], start_s: float, *, pass_radius_m: float = 5.0,
                 lost_after_s: float = 5.0, trail_points: int = 300, trail_step_m: float = 1.0) -> None:
        for name, v in (("pass_radius_m", pass_radius_m), ("lost_after_s", lost_after_s),
                        ("trail_step_m", trail_step_m)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v} not understood.")
        if trail_points < 2:
            raise ValueError(f"trail_points={trail_points} not understood.")
        names = [t.name for t in targets]
        if len(set(names)) != len(names):
            raise ValueError("target names must be unique.")
        self.targets = targets
        self.start_s = start_s
        self.pass_radius_m = pass_radius_m
        self.lost_after_s = lost_after_s
        self.trail_points = trail_points
        self.trail_step_m = trail_step_m
        self._vehicles: dict[int, _Vehicle] = {}
        self._last_pass_s: dict[str, float] = {}
        self._passed_by: dict[str, int] = {}

    def update(self, rec: TelemetryLike) -> None:
        """Take one record."""
        v = self._vehicles.setdefault(rec.sysid, _Vehicle(rec.sysid, trail=deque(maxlen=self.trail_points)))
        if rec.heartbeat:
            v.last_heartbeat_s = rec.time_s
        for k in _FIELDS:
            val = getattr(rec, k)
            if val is not None:
                v.state[k] = val
        if rec.lat_deg is None or rec.lon_deg is None:
            return
        lat, lon = rec.lat_deg, rec.lon_deg
        if not v.trail or horizontal_distance_m(*v.trail[-1], lat, lon) >= self.trail_step_m:
            v.trail.append((lat, lon))
        airborne = (rec.rel_alt_m or 0.0) > 1.0
        for t in self.targets:
            if airborne and horizontal_distance_m(lat, lon, t.lat_deg, t.lon_deg) <= self.pass_radius_m:
                self._last_pass_s[t.name] = rec.time_s
                self._passed_by[t.name] = rec.sysid

    def bar(self, t: WatchedTarget, now_s: float) -> dict[str, Any]:
        """One target's bar: wait, planned lag, state."""
        last = self._last_pass_s.get(t.name)
        since = now_s - (self.start_s if last is None else last)
        state = "unplanned"
        if t.planned_lag_s is not None:
            frac = since / t.planned_lag_s
            state = "red" if frac > 1.0 else "amber" if frac >= AMBER_FRACTION else "ok"
        return {"name": t.name, "since_s": round(max(since, 0.0), 2), "planned_s": t.planned_lag_s,
                "weight": t.weight, "passed": last is not None, "by_sysid": self._passed_by.get(t.name),
                "state": state}

    def snapshot(self, now_s: float) -> dict[str, Any]:
        """Everything the page draws at ``now_s``, as JSON-ready data."""
        vehicles = []
        for sysid in sorted(self._vehicles):
            v = self._vehicles[sysid]
            hb = v.last_heartbeat_s
            lost = hb is None or now_s - hb > self.lost_after_s
            vehicles.append({"sysid": sysid, **v.state, "lost": lost,
                             "heartbeat_age_s": None if hb is None else round(now_s - hb, 2),
                             "trail": [[round(a, 7), round(b, 7)] for a, b in v.trail]})
        return {"time_s": round(now_s - self.start_s, 2), "vehicles": vehicles,
                "targets": [self.bar(t, now_s) for t in self.targets]}
