"""What a fleet flight achieved, measured from several vehicles' tracks (pure: no I/O; issue 19).

Every track is sampled in the fleet's one **simulated** clock (the emulator stamps
``time_boot_ms`` in sim time, the same clock for every vehicle), as
``(t_s, lat_deg, lon_deg, alt_m, rel_alt_m)``: ``alt_m`` above mean sea level (the
vertical separation compares it), ``rel_alt_m`` above the vehicle's home (it says
whether the vehicle is airborne: above :data:`AIRBORNE_ALT_M`).

* **Revisits** (:func:`fleet_revisits`): a target's visits are the entries into its
  acceptance circle (:func:`mavsurv.flight.timelag.target_visits`) by **any** vehicle,
  counted only while that vehicle is airborne, merged in time order.  Over a
  measurement window ``[from_s, to_s]`` its measured worst revisit is the largest of

  - the intervals between two consecutive merged visits that both lie in the window, and
  - the open tail from its last visit in the window to ``to_s`` (a lower bound on the
    interval then running: a target left unwatched at the end counts);

  the time before its first visit in the window is not an interval and is left out.
  **Warm-up cut**: the caller chooses ``from_s`` (:func:`steady_start_s`): after it,
  every sortie in the air is one the periodic relief schedule has in steady state.
* **Sorties** (:func:`vehicle_sorties`): maximal runs of airborne samples; the battery at
  landing is the first battery report at or after touchdown, before the next take-off;
  the distance is the horizontal length of the sortie's samples (ground sample before
  take-off to ground sample after landing).
* **Separation** (:func:`min_separation`): between every two vehicles over the time both
  are airborne (both samples of each one's bracketing segment airborne).  Positions are
  interpolated **linearly** between a vehicle's samples; on the union of both vehicles'
  sample times each piece is a straight relative motion, so the minimum horizontal and
  vertical distances over it are exact closed forms (no sub-sampling).  An instant is
  separated when the vertical distance is at least ``layer_m`` (less
  :data:`VERTICAL_TOLERANCE_M`, telemetry's millimetre altitude rounding) **or** the
  horizontal distance is at least ``horizontal_min_m`` (10 m).  ``min_horizontal_within_layer_m``
  is the least horizontal distance at an instant closer than a layer vertically (None: never);
  ``closest_pair``/``closest_at_s`` name where it happened (else where the least horizontal one did).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pymap3d

from mavsurv.flight.timelag import TrackPoint, target_visits, track_distance_m
from mavsurv.survey.fleet_spec import HORIZONTAL_SEPARATION_M

FleetSample = tuple[float, float, float, float, float]
"""(t_s, lat_deg, lon_deg, alt_m above MSL, rel_alt_m above home)."""
BatterySample = tuple[float, float]
"""(t_s, remaining_pct)."""

#: Above this height over its home (m) a vehicle counts as airborne.
AIRBORNE_ALT_M = 0.5
#: Vertical separation is judged to this tolerance: GLOBAL_POSITION_INT gives altitude in mm.
VERTICAL_TOLERANCE_M = 0.01
#: Horizontal separation that suffices whatever the vertical one (issue 19, item 6).
HORIZONTAL_MIN_M = HORIZONTAL_SEPARATION_M


@dataclass(frozen=True, slots=True, kw_only=True)
class TargetRevisit:
    """One target's merged visits over a window (see the module text)."""

    visits: int
    intervals: int
    max_interval_s: float | None
    open_tail_s: float | None
    worst_s: float | None
    by_sysid: Mapping[int, int]

    def to_dict(self) -> dict[str, object]:
        """The JSON form."""
        def r(x: float | None) -> float | None:
            return None if x is None else round(x, 3)
        return {"visits": self.visits, "intervals": self.intervals, "max_interval_s": r(self.max_interval_s),
                "open_tail_s": r(self.open_tail_s), "worst_revisit_s": r(self.worst_s),
                "visits_by_sysid": {str(k): v for k, v in sorted(self.by_sysid.items())}}


@dataclass(frozen=True, slots=True, kw_only=True)
class SortieFlown:
    """One take-off to landing of one vehicle (``land_s`` None: still airborne at the end)."""

    takeoff_s: float
    land_s: float | None
    distance_m: float
    battery_at_landing_pct: float | None

    def to_dict(self) -> dict[str, object]:
        """The JSON form."""
        return {"takeoff_s": round(self.takeoff_s, 3),
                "land_s": None if self.land_s is None else round(self.land_s, 3),
                "distance_m": round(self.distance_m, 3), "battery_at_landing_pct": self.battery_at_landing_pct}


@dataclass(frozen=True, slots=True, kw_only=True)
class Separation:
    """The least distances between any two airborne vehicles (see the module text)."""

    min_horizontal_m: float | None
    min_vertical_m: float | None
    min_horizontal_within_layer_m: float | None
    closest_pair: tuple[int, int] | None
    closest_at_s: float | None
    together_s: float
    layer_m: float
    horizontal_min_m: float
    separated: bool

    def to_dict(self) -> dict[str, object]:
        """The JSON form."""
        def r(x: float | None) -> float | None:
            return None if x is None else round(x, 3)
        return {"min_horizontal_m": r(self.min_horizontal_m), "min_vertical_m": r(self.min_vertical_m),
                "min_horizontal_within_layer_m": r(self.min_horizontal_within_layer_m),
                "closest_pair": None if self.closest_pair is None else list(self.closest_pair),
                "closest_at_s": r(self.closest_at_s), "airborne_together_s": round(self.together_s, 3),
                "layer_m": self.layer_m, "horizontal_min_m": self.horizontal_min_m,
                "separated": self.separated}


def airborne_segments(track: Sequence[FleetSample]) -> list[list[FleetSample]]:
    """Maximal runs of airborne samples, each with the ground sample before and after it (if any)."""
    out: list[list[FleetSample]] = []
    i, n = 0, len(track)
    while i < n:
        if track[i][4] <= AIRBORNE_ALT_M:
            i += 1
            continue
        j = i
        while j < n and track[j][4] > AIRBORNE_ALT_M:
            j += 1
        out.append(list(track[max(i - 1, 0):min(j + 1, n)]))
        i = j
    return out


def merged_revisit(entries: Mapping[int, Sequence[float]], from_s: float, to_s: float) -> TargetRevisit:
    """Merge one target's entry times per vehicle and measure them over ``[from_s, to_s]``."""
    if not to_s >= from_s:
        raise ValueError(f"window [{from_s}, {to_s}] not understood.")
    merged = sorted((t, sid) for sid, ts in entries.items() for t in ts if from_s <= t <= to_s)
    times = [t for t, _ in merged]
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    tail = to_s - times[-1] if times else None
    worst_parts = [x for x in (max(gaps) if gaps else None, tail) if x is not None]
    by: dict[int, int] = {}
    for _, sid in merged:
        by[sid] = by.get(sid, 0) + 1
    return TargetRevisit(visits=len(times), intervals=len(gaps), max_interval_s=max(gaps) if gaps else None,
                         open_tail_s=tail, worst_s=max(worst_parts) if len(times) >= 2 else None, by_sysid=by)


def entry_times(track: Sequence[FleetSample], lat_deg: float, lon_deg: float, radius_m: float) -> list[float]:
    """Entries of one vehicle into a target's acceptance circle while airborne."""
    out: list[float] = []
    for seg in airborne_segments(track):
        pts: list[TrackPoint] = [(s[0], s[1], s[2], s[4]) for s in seg if s[4] > AIRBORNE_ALT_M]
        out.extend(target_visits(pts, lat_deg, lon_deg, radius_m).entry_times_s)
    return out


def fleet_revisits(
    tracks: Mapping[int, Sequence[FleetSample]], targets: Mapping[str, tuple[float, float]],
    radius_m: float, from_s: float, to_s: float,
) -> dict[str, TargetRevisit]:
    """Per target, its merged visits by any vehicle measured over ``[from_s, to_s]``."""
    return {name: merged_revisit({sid: entry_times(tr, lat, lon, radius_m) for sid, tr in tracks.items()},
                                 from_s, to_s)
            for name, (lat, lon) in targets.items()}


def steady_start_s(sorties: Sequence[tuple[float, float]], period_s: float, start_s: float = 0.0) -> float:
    """The warm-up cut: from when every sortie in the air is one the launched schedule flies.

    The schedule launches each sortie ``(takeoff_s, land_s)`` at ``start_s + takeoff_s + k *
    period_s`` for k = 0, 1, ...; in steady state the sorties of k < 0 would be flying too,
    the last of them until ``start_s + max(land_s) - period_s``.  From then on the flown
    schedule is the periodic one.
    """
    if not period_s > 0:
        raise ValueError(f"period_s={period_s} not understood.")
    latest = max((land for _t, land in sorties), default=0.0)
    return start_s + max(0.0, latest - period_s)


def vehicle_sorties(track: Sequence[FleetSample], battery: Sequence[BatterySample]) -> list[SortieFlown]:
    """One vehicle's sorties (see the module text)."""
    segs = airborne_segments(track)
    out: list[SortieFlown] = []
    for k, seg in enumerate(segs):
        air = [s for s in seg if s[4] > AIRBORNE_ALT_M]
        landed = seg[-1][4] <= AIRBORNE_ALT_M
        land_s = seg[-1][0] if landed else None
        nxt = segs[k + 1][0][0] if k + 1 < len(segs) else math.inf
        pct: float | None = None
        if land_s is not None:
            after = [p for t, p in battery if land_s <= t < nxt]
            pct = after[0] if after else None
        pts: list[TrackPoint] = [(s[0], s[1], s[2], s[4]) for s in seg]
        out.append(SortieFlown(takeoff_s=air[0][0], land_s=land_s, distance_m=track_distance_m(pts),
                               battery_at_landing_pct=pct))
    return out


def _enu(track: Sequence[FleetSample], lat0: float, lon0: float) -> np.ndarray:
    """Columns t, east, north, alt_m, airborne (0/1) of a track."""
    a = np.asarray(track, dtype=float).reshape(-1, 5)
    e, n, _u = pymap3d.geodetic2enu(a[:, 1], a[:, 2], 0.0, lat0, lon0, 0.0)
    out: np.ndarray = np.column_stack([a[:, 0], np.asarray(e), np.asarray(n), a[:, 3], (a[:, 4] > AIRBORNE_ALT_M)])
    return out


def _pair_pieces(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Relative (east, north, up) at the start and end of each piece both are airborne, and its times."""
    lo, hi = max(a[0, 0], b[0, 0]), min(a[-1, 0], b[-1, 0])
    if not hi > lo:
        return None
    grid = np.unique(np.concatenate([a[:, 0], b[:, 0]]))
    grid = grid[(grid >= lo) & (grid <= hi)]
    if len(grid) < 2:
        return None
    t0, t1 = grid[:-1], grid[1:]
    mid = (t0 + t1) / 2

    def pos(v: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(t, v[:, 0], v[:, c]) for c in (1, 2, 3)])

    def flying(v: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(v[:, 0], mid, side="right") - 1, 0, len(v) - 2)
        up: np.ndarray = (v[k, 4] > 0) & (v[k + 1, 4] > 0)
        return up

    keep = flying(a) & flying(b)
    if not keep.any():
        return None
    d0 = pos(a, t0[keep]) - pos(b, t0[keep])
    d1 = pos(a, t1[keep]) - pos(b, t1[keep])
    return d0, d1, t0[keep], t1[keep]


def _min_on_pieces(d0: np.ndarray, d1: np.ndarray, s_lo: np.ndarray, s_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least horizontal distance over s in [s_lo, s_hi] of each piece d0 + s (d1 - d0), and its s."""
    h0, dh = d0[:, :2], d1[:, :2] - d0[:, :2]
    aa = (dh * dh).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(aa > 0, -(h0 * dh).sum(axis=1) / aa, s_lo)
    s = np.clip(s, s_lo, s_hi)
    p = h0 + s[:, None] * dh
    return np.hypot(p[:, 0], p[:, 1]), s


def min_separation(
    tracks: Mapping[int, Sequence[FleetSample]], layer_m: float, horizontal_min_m: float = HORIZONTAL_MIN_M,
) -> Separation:
    """The least separations between any two airborne vehicles (see the module text)."""
    if not (math.isfinite(layer_m) and layer_m >= 0):
        raise ValueError(f"layer_m={layer_m} not understood.")
    items = [(sid, tr) for sid, tr in sorted(tracks.items()) if len(tr) >= 2]
    if not items:
        return Separation(min_horizontal_m=None, min_vertical_m=None, min_horizontal_within_layer_m=None,
                          closest_pair=None, closest_at_s=None, together_s=0.0, layer_m=layer_m,
                          horizontal_min_m=horizontal_min_m, separated=True)
    lat0, lon0 = items[0][1][0][1], items[0][1][0][2]
    enu = {sid: _enu(tr, lat0, lon0) for sid, tr in items}
    best_h: float | None = None
    best_v: float | None = None
    best_in: float | None = None
    pair: tuple[int, int] | None = None
    at: float | None = None
    hpair: tuple[int, int] | None = None
    hat: float | None = None
    together = 0.0
    lim = layer_m - VERTICAL_TOLERANCE_M
    for sa, sb in combinations(enu, 2):
        pieces = _pair_pieces(enu[sa], enu[sb])
        if pieces is None:
            continue
        d0, d1, t0, t1 = pieces
        together += float((t1 - t0).sum())
        zeros, ones = np.zeros(len(t0)), np.ones(len(t0))
        h, _s = _min_on_pieces(d0, d1, zeros, ones)
        v0, v1 = d0[:, 2], d1[:, 2]
        crosses = np.sign(v0) != np.sign(v1)
        v = np.where(crosses, 0.0, np.minimum(np.abs(v0), np.abs(v1)))
        kh = int(np.argmin(h))
        if best_h is None or float(h[kh]) < best_h:
            best_h, hpair, hat = float(h[kh]), (sa, sb), float(t0[kh])
        best_v = float(v.min()) if best_v is None else min(best_v, float(v.min()))
        # The part of each piece closer than a layer vertically: |v0 + s (v1 - v0)| < lim, an interval.
        dv = v1 - v0
        with np.errstate(invalid="ignore", divide="ignore"):
            ra, rb = (-lim - v0) / dv, (lim - v0) / dv
        flat = dv == 0
        s_lo = np.where(flat, np.where(np.abs(v0) < lim, 0.0, 1.0), np.clip(np.minimum(ra, rb), 0.0, 1.0))
        s_hi = np.where(flat, np.where(np.abs(v0) < lim, 1.0, 0.0), np.clip(np.maximum(ra, rb), 0.0, 1.0))
        close = s_hi > s_lo
        if close.any():
            hin, s_at = _min_on_pieces(d0[close], d1[close], s_lo[close], s_hi[close])
            k = int(np.argmin(hin))
            if best_in is None or float(hin[k]) < best_in:
                best_in = float(hin[k])
                pair = (sa, sb)
                at = float(t0[close][k] + s_at[k] * (t1[close][k] - t0[close][k]))
    if pair is None:
        pair, at = hpair, hat
    return Separation(min_horizontal_m=best_h, min_vertical_m=best_v, min_horizontal_within_layer_m=best_in,
                      closest_pair=pair, closest_at_s=at, together_s=together, layer_m=layer_m,
                      horizontal_min_m=horizontal_min_m, separated=best_in is None or best_in >= horizontal_min_m)
