"""Visits and time lag of surveillance targets from a flown track (pure: no I/O).

The paper's *time lag* of a target is how long it stays unobserved between
two passes of the drone.  Here a **visit** is an entry event: the track comes
within ``acceptance_radius_m`` of the target's latitude/longitude after having
been outside it.  The track is treated as straight segments between samples, so
a pass that cuts through the circle between two samples still counts, and the
entry time is interpolated to where the segment crosses the circle.

For each target this gives the time of the first visit, the number of visits
and the worst revisit interval (``max_revisit_s``: the largest time between two
consecutive entries, ``None`` with fewer than two visits) — the worst time lag
over a patrol loop.

Distances are taken on the WGS-84 local tangent plane (pymap3d ENU, as in
:mod:`mavsurv.survey.grid`) at the target, or at the first point of a pair:
millimetre-accurate over a survey area's few kilometres.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import pymap3d

from mavsurv.survey.grid import horizontal_distance_m

TrackPoint = tuple[float, float, float, float]
"""(t_s, lat_deg, lon_deg, rel_alt_m)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class TargetVisits:
    """Visits of one target.

    Args:
        first_visit_s: time of the first entry (track time), None if never visited.
        visits: number of entry events.
        max_revisit_s: largest interval between consecutive entries, None with < 2 visits.
        entry_times_s: all entry times, ascending.
    """

    first_visit_s: float | None
    visits: int
    max_revisit_s: float | None
    entry_times_s: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.visits != len(self.entry_times_s):
            raise ValueError(f"visits={self.visits} with {len(self.entry_times_s)} entry times not understood.")

    def to_dict(self) -> dict[str, float | int | None]:
        """The JSON form: first_visit_s, visits, max_revisit_s."""
        return {"first_visit_s": self.first_visit_s, "visits": self.visits, "max_revisit_s": self.max_revisit_s}


def _enu_m(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """(east, north) metres of a point on the WGS-84 tangent plane at (lat0, lon0), by pymap3d."""
    e, n, _u = pymap3d.geodetic2enu(lat_deg, lon_deg, 0.0, lat0_deg, lon0_deg, 0.0)
    return float(e), float(n)


def track_distance_m(track: Sequence[TrackPoint]) -> float:
    """Horizontal length of a track in metres."""
    return sum(
        horizontal_distance_m(a[1], a[2], b[1], b[2]) for a, b in zip(track, track[1:], strict=False)
    )


def _first_entry_fraction(p: tuple[float, float], q: tuple[float, float], r: float) -> float | None:
    """Smallest s in [0, 1] where p + s (q - p) is within r of the origin, or None."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    a = dx * dx + dy * dy
    c = p[0] * p[0] + p[1] * p[1] - r * r
    if c <= 0.0:
        return 0.0
    if a == 0.0:
        return None
    b = 2.0 * (p[0] * dx + p[1] * dy)
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return None
    s = (-b - math.sqrt(disc)) / (2.0 * a)
    return s if 0.0 <= s <= 1.0 else None


def target_visits(
    track: Sequence[TrackPoint], lat_deg: float, lon_deg: float, acceptance_radius_m: float
) -> TargetVisits:
    """Visits of one target along a track.

    Args:
        track: samples ``(t_s, lat_deg, lon_deg, rel_alt_m)`` in time order.
        lat_deg: target latitude.
        lon_deg: target longitude.
        acceptance_radius_m: a visit is coming within this horizontal distance.

    Returns:
        The target's visits.
    """
    if not acceptance_radius_m > 0:
        raise ValueError(f"acceptance_radius_m={acceptance_radius_m} not understood.")
    pts = [(t, _enu_m(la, lo, lat_deg, lon_deg)) for t, la, lo, _alt in track]
    for (t0, _), (t1, _) in zip(pts, pts[1:], strict=False):
        if t1 < t0:
            raise ValueError(f"track time goes backwards ({t0} -> {t1}) not understood.")
    r = acceptance_radius_m
    entries: list[float] = []
    inside = False
    if pts and math.hypot(*pts[0][1]) <= r:
        entries.append(pts[0][0])
        inside = True
    for (t0, p), (t1, q) in zip(pts, pts[1:], strict=False):
        if not inside:
            s = _first_entry_fraction(p, q, r)
            if s is not None:
                entries.append(t0 + s * (t1 - t0))
        # The state after the segment is where its end lies: a segment that
        # passes through the circle is an entry followed by an exit.
        inside = math.hypot(*q) <= r
    gaps = [b - a for a, b in zip(entries, entries[1:], strict=False)]
    return TargetVisits(
        first_visit_s=entries[0] if entries else None,
        visits=len(entries),
        max_revisit_s=max(gaps) if gaps else None,
        entry_times_s=tuple(entries),
    )


def time_lags(
    track: Sequence[TrackPoint],
    targets: Mapping[str, tuple[float, float]],
    acceptance_radius_m: float,
) -> dict[str, TargetVisits]:
    """Visits of every target along a track.

    Args:
        track: samples ``(t_s, lat_deg, lon_deg, rel_alt_m)`` in time order.
        targets: name -> (lat_deg, lon_deg).
        acceptance_radius_m: a visit is coming within this horizontal distance.

    Returns:
        name -> visits, in the order of ``targets``.
    """
    return {
        name: target_visits(track, lat, lon, acceptance_radius_m) for name, (lat, lon) in targets.items()
    }


def visit_order(visits: Mapping[str, TargetVisits]) -> list[str]:
    """Names of the visited targets sorted by first visit time."""
    seen = [(v.first_visit_s, name) for name, v in visits.items() if v.first_visit_s is not None]
    return [name for _, name in sorted(seen)]


def normalise_track(samples: Iterable[TrackPoint], t0_s: float | None = None) -> list[TrackPoint]:
    """Sort samples by time, drop repeated timestamps and shift time so it starts at ``t0_s``.

    Args:
        samples: raw samples (may repeat, e.g. duplicated telemetry packets).
        t0_s: the time that becomes 0; the first sample's time when None.
    """
    out: list[TrackPoint] = []
    for s in sorted(samples, key=lambda x: x[0]):
        if out and s[0] == out[-1][0]:
            continue
        out.append(s)
    if not out:
        return out
    base = out[0][0] if t0_s is None else t0_s
    return [(t - base, la, lo, alt) for t, la, lo, alt in out]


def local_xy(origin: tuple[float, float], latlon: tuple[float, float]) -> tuple[float, float]:
    """(east, north) metres of ``latlon`` from ``origin`` (the tangent plane of :func:`horizontal_distance_m`)."""
    return _enu_m(latlon[0], latlon[1], origin[0], origin[1])
