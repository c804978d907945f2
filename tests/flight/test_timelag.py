"""Time lag from hand-made tracks: entries, fly-through between samples, revisits, bad input."""

from __future__ import annotations

import math

import pytest

from mavsurv.flight.timelag import (
    horizontal_distance_m,
    normalise_track,
    target_visits,
    time_lags,
    track_distance_m,
    visit_order,
)

LAT0, LON0 = 47.0, 8.0
# metres per degree at 47 deg (WGS-84), for building tracks in metres
_DLAT = horizontal_distance_m(LAT0, LON0, LAT0 + 1e-3, LON0) / 1e-3
_DLON = horizontal_distance_m(LAT0, LON0, LAT0, LON0 + 1e-3) / 1e-3


def pt(t: float, east_m: float, north_m: float) -> tuple[float, float, float, float]:
    return (t, LAT0 + north_m / _DLAT, LON0 + east_m / _DLON, 30.0)


def test_distance_matches_wgs84_scale() -> None:
    # 1e-3 deg of latitude at 47 N is 111.2 m on the ellipsoid (1.0 deg = 111.2 km there)
    assert horizontal_distance_m(LAT0, LON0, LAT0 + 1e-3, LON0) == pytest.approx(111.2, abs=0.05)
    track = [pt(0, 0, 0), pt(1, 30, 0), pt(2, 30, 40)]
    assert track_distance_m(track) == pytest.approx(70.0, abs=1e-4)


def test_single_pass_through_between_samples_is_one_visit_with_interpolated_time() -> None:
    # samples at -50 m and +50 m east; the target sits at the origin, radius 5 m:
    # the segment crosses the circle at -5 m, i.e. 45 % of the way through [10 s, 20 s]
    track = [pt(10, -50, 0), pt(20, 50, 0), pt(30, 150, 0)]
    v = target_visits(track, LAT0, LON0, 5.0)
    assert v.visits == 1
    assert v.first_visit_s == pytest.approx(14.5, abs=1e-6)
    assert v.max_revisit_s is None


def test_hovering_inside_counts_once_and_loops_give_worst_revisit() -> None:
    track = [pt(0, 100, 0)]
    # three passes over the target at t = 10, 40 and 100 s, hovering for a while each time
    for visit_t in (10.0, 40.0, 100.0):
        track += [pt(visit_t - 1, 20, 0), pt(visit_t, 0, 0), pt(visit_t + 3, 1, 0), pt(visit_t + 4, 20, 0)]
    v = target_visits(track, LAT0, LON0, 5.0)
    assert v.visits == 3
    assert v.entry_times_s[0] == pytest.approx(9 + 15 / 20, abs=1e-6)
    assert v.max_revisit_s == pytest.approx(60.0, abs=1e-6)


def test_never_visited_and_start_inside() -> None:
    track = [pt(0, 0, 1), pt(5, 0, 50)]
    far = time_lags(track, {"far": (LAT0 + 0.01, LON0)}, 5.0)["far"]
    assert (far.first_visit_s, far.visits, far.max_revisit_s) == (None, 0, None)
    near = target_visits(track, LAT0, LON0, 5.0)
    assert near.first_visit_s == 0.0 and near.visits == 1
    assert far.to_dict() == {"first_visit_s": None, "visits": 0, "max_revisit_s": None}


def test_visit_order_and_bad_input() -> None:
    track = [pt(0, 0, 0), pt(10, 100, 0), pt(20, 100, 100)]
    targets = {"b": (LAT0 + 100 / _DLAT, LON0 + 100 / _DLON), "a": (LAT0, LON0 + 100 / _DLON)}
    lags = time_lags(track, targets, 3.0)
    assert visit_order(lags) == ["a", "b"]
    assert lags["a"].first_visit_s == pytest.approx(9.7, abs=1e-6)
    with pytest.raises(ValueError, match="backwards"):
        target_visits([pt(5, 0, 0), pt(1, 0, 0)], LAT0, LON0, 1.0)
    with pytest.raises(ValueError, match="acceptance_radius_m"):
        target_visits(track, LAT0, LON0, 0.0)
    assert math.isfinite(track_distance_m([]))


def test_normalise_track_sorts_dedups_and_shifts() -> None:
    raw = [pt(12, 0, 0), pt(10, 1, 0), pt(12, 0, 0), pt(11, 2, 0)]
    out = normalise_track(raw, t0_s=10.0)
    assert [p[0] for p in out] == [0.0, 1.0, 2.0]
    assert normalise_track([]) == []
